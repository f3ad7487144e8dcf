#pragma once
// A small deterministic random generator for the simulator. The standard distributions
// (std::normal_distribution, std::uniform_int_distribution) are implementation-defined, so a
// scene generated with one standard library could differ from another; everything here is
// specified bit for bit: splitmix64 seeding, xoshiro256** steps, Box-Muller normals.

#include <cmath>
#include <cstdint>
#include <string_view>

namespace pom::sim {

//! splitmix64: the seeding and hashing step (Steele, Lea, Flood 2014).
inline std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

//! Mixes values into one seed: hash_seed(seed, stream, frame) gives independent streams.
inline std::uint64_t hash_seed(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0) {
  std::uint64_t s = a;
  std::uint64_t h = splitmix64(s);
  s = h ^ (b + 0x632BE59BD9B4E019ull);
  h = splitmix64(s);
  s = h ^ (c + 0x8CB92BA72F3D8DD7ull);
  return splitmix64(s);
}

//! FNV-1a of a name, to derive a stream from a string (scenario name, noise stream).
inline std::uint64_t hash_name(std::string_view s) {
  std::uint64_t h = 1469598103934665603ull;
  for (char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) {
    std::uint64_t s = seed;
    for (auto& w : s_) w = splitmix64(s);
  }

  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  //! Uniform in [0, 1).
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  //! Uniform integer in [lo, hi] (inclusive).
  int integer(int lo, int hi) {
    if (hi <= lo) return lo;
    const std::uint64_t n = std::uint64_t(hi - lo) + 1;
    return lo + int(next() % n);
  }
  bool chance(double p) { return uniform() < p; }
  //! Standard normal (Box-Muller, one of the pair; no cached state so streams stay simple).
  double normal() {
    double u1 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  //! Picks an index of a non-empty container.
  template <typename C>
  std::size_t index(const C& c) {
    return std::size_t(integer(0, int(c.size()) - 1));
  }
  //! Fisher-Yates shuffle.
  template <typename C>
  void shuffle(C& c) {
    for (int i = int(c.size()) - 1; i > 0; --i) std::swap(c[i], c[integer(0, i)]);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

}  // namespace pom::sim
