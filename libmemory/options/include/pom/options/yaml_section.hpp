#pragma once
// Typed reading of one YAML map, with every key checked: a value of the wrong type, a number
// outside its Range, a value outside its set of names, a map where a scalar is expected, or a
// key nobody declared is an OptionError naming the file and the dotted key ("config reid.yaml:
// key 'mode' must be one of lossless, realtime"; "config memory.yaml: key
// 'static_reid.iou_gate' must be a number in [0, 1], got -1"). Missing keys leave the value as
// it was (the default).

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace pom::options {

//! A bad flag, config file or config key; the message names it.
class OptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! The values a numeric key allows: [lo, hi], either end open. A floating-point value must
//! also be finite (NaN and infinities are outside every range).
struct Range {
  double lo = 0, hi = 0;
  bool lo_open = false, hi_open = false;

  static Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  //! (lo, hi]
  static Range above(double lo, double hi) { return {lo, hi, true, false}; }
  //! [lo, hi)
  static Range below(double lo, double hi) { return {lo, hi, false, true}; }
  bool contains(double v) const {
    return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  //! "[0, 1]", "(0, 1]"
  std::string text() const;
  //! A bound or a value as text: whole numbers without a fraction (1000000), others as
  //! iostream prints them (0.05, nan).
  static std::string format(double v);
};

class YamlSection {
 public:
  //! `node` may be null (an absent section: every key keeps its default) or a map. `path` is
  //! the dotted key of this section ("" for the root), `source` the file name for messages.
  YamlSection(YAML::Node node, std::string path, std::string source);

  //! Reads `key` into `value` when present; throws when it does not convert to T.
  template <typename T>
  void get(const char* key, T& value) {
    known_.insert(key);
    const YAML::Node v = lookup(key);
    if (!v) return;
    try {
      value = v.as<T>();
    } catch (const YAML::Exception&) {
      fail(key, "has the wrong type");
    }
  }

  //! Reads a numeric `key` into `value` when present; throws unless it is a number (an integer
  //! for an integer T) in `range`.
  template <typename T>
  void get(const char* key, T& value, const Range& range) {
    known_.insert(key);
    const YAML::Node v = lookup(key);
    if (v && !number_in(v, range, value)) out_of_range(key, v, range, std::is_integral_v<T>, "");
  }
  //! The same for a list of numbers, each in `range`.
  template <typename T>
  void get(const char* key, std::vector<T>& values, const Range& range) {
    known_.insert(key);
    const YAML::Node v = lookup(key);
    if (!v) return;
    if (!v.IsSequence()) fail(key, "must be a list of numbers in " + range.text());
    std::vector<T> out(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!number_in(v[i], range, out[i])) {
        out_of_range(key, v[i], range, std::is_integral_v<T>, "item " + std::to_string(i) + " ");
      }
    }
    values = std::move(out);
  }

  //! Reads a string key that must be one of `names` into the matching enum value.
  template <typename E>
  void get_enum(const char* key, E& value, const std::vector<std::pair<std::string, E>>& names) {
    std::string s;
    get(key, s);
    if (!lookup(key)) return;
    for (const auto& [name, e] : names) {
      if (name == s) {
        value = e;
        return;
      }
    }
    fail(key, "must be one of " + join(names) + ", got '" + s + "'");
  }

  //! True when the section has `key` (and marks it known).
  bool has(const char* key);
  //! The nested map `key` (an absent key gives an empty section).
  YamlSection child(const char* key);
  //! Throws for the first key of this map that no get/child/has asked for.
  void finish() const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  //! The dotted name of `key` in this section ("split.depth_tolerance").
  std::string name(const std::string& key) const;
  const std::string& source() const { return source_; }

 private:
  YAML::Node lookup(const char* key) const;
  //! `n` as a T in `range`; false when it is not a number, not an integer for an integer T, or
  //! outside the range. Integers go through long long, so that -1 for an unsigned key is out of
  //! range rather than of the wrong type.
  template <typename T>
  static bool number_in(const YAML::Node& n, const Range& range, T& out) {
    static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>, "a numeric key");
    using Read = std::conditional_t<std::is_integral_v<T>, long long, double>;
    Read x{};
    try {
      x = n.as<Read>();
    } catch (const YAML::Exception&) {
      return false;
    }
    if (!range.contains(double(x))) return false;
    out = static_cast<T>(x);
    return true;
  }
  [[noreturn]] void out_of_range(const char* key, const YAML::Node& v, const Range& range,
                                 bool integer, const std::string& item) const;
  template <typename E>
  static std::string join(const std::vector<std::pair<std::string, E>>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : ", ") + n.first;
    return out;
  }

  YAML::Node node_;
  std::string path_;
  std::string source_;
  std::set<std::string> known_;
};

//! Loads a YAML file; throws OptionError naming the file when it cannot be read or parsed.
YAML::Node load_yaml_file(const std::string& path);

}  // namespace pom::options
