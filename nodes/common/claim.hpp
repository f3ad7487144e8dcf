#pragma once
// Claims on a domain: who may be the memory owner (pom/owner) or the sensor source of a replay
// (pom/source). A claimant announces itself (a random token, pid, host, what it serves, its
// start time), first as claiming, then as serving once no rival precedes it for the claim
// window; a claimant or a server that sees a rival that precedes it gives way (exits). Readers
// follow the serving claim that precedes every other, and take pom/object and pom/update_ack
// samples only from it (docs/protocol.md, "One owner per domain").
//
// This file is the decision logic only (no DDS): the roster of announcements, the precedence
// rule, and the buffer that holds samples of an owner the roster cannot place yet. The DDS side
// is claim_topic.hpp.

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pom::node {

enum class ClaimState : std::uint8_t { kClaiming = 0, kServing = 1 };

//! One announcement (the IDL's Claim).
struct ClaimInfo {
  std::uint64_t token = 0;  //!< random, chosen at start; samples of an owner carry it
  ClaimState state = ClaimState::kClaiming;
  std::string resource;       //!< what it serves: the owner's database, the replay's recording
  std::string host;           //!< hostname
  int pid = 0;                //!< process id on that host
  std::int64_t start_ns = 0;  //!< wall clock when it began to claim
  bool serving() const { return state == ClaimState::kServing; }
};

//! True when `a` wins over `b`: a serving claim over a claiming one (an owner that is already
//! serving is never displaced by a newcomer, whatever the clocks say), then the earlier start,
//! then the smaller token (two claims of the same instant resolve the same way everywhere).
bool precedes(const ClaimInfo& a, const ClaimInfo& b);

//! "pid 4242 on host robot1, /data/memory.db (token 3f2a..., serving since 2024-06-10 12:00:01)"
std::string describe(const ClaimInfo& c);

//! A claim refused because another one precedes it; the message names the other.
class ClaimRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! What a reader does with a sample that carries an owner token.
enum class Verdict {
  kAccept,  //!< from the owner followed
  kHold,    //!< from an owner the roster cannot place yet (not announced, or not leading now)
  kDrop,    //!< from an owner that went away without leading
};

//! The announcements seen on one claim topic, and which one a reader follows.
class ClaimRoster {
 public:
  //! An announcement arrived (new, or a change of state).
  void announce(const ClaimInfo& c);
  //! Its announcement was disposed, or its writer went away (lease expired, process ended).
  void gone(std::uint64_t token);

  //! The claim followed: the serving claim that precedes every other serving one. When it goes
  //! away it stays followed (its last samples are still taken) until another one serves.
  const ClaimInfo* followed() const;
  Verdict verdict(std::uint64_t token) const;
  //! The alive claim other than `self` that precedes it (the first by precedence), if any.
  std::optional<ClaimInfo> rival_of(const ClaimInfo& self) const;
  //! Alive announcements, by token.
  const std::map<std::uint64_t, ClaimInfo>& alive() const { return alive_; }
  //! Counts changes of the followed claim (a reader logs them).
  std::uint64_t generation() const { return generation_; }

 private:
  void elect();
  std::map<std::uint64_t, ClaimInfo> alive_;
  std::set<std::uint64_t> gone_;
  std::optional<ClaimInfo> followed_;
  std::uint64_t generation_ = 0;
};

//! Samples held until the roster places their owner: passed on in arrival order once it is
//! followed, discarded once it went away without being followed, or when held longer than
//! `max_age` (an owner that never announced itself: a replayed recording of pom/object) or
//! beyond `limit` samples (the oldest first).
template <typename V>
class HeldSamples {
 public:
  using Clock = std::chrono::steady_clock;
  explicit HeldSamples(std::size_t limit = 100000,
                       std::chrono::milliseconds max_age = std::chrono::seconds(15))
      : limit_(limit), max_age_(max_age) {}

  //! A new sample of owner `token`, arrived at `now`: delivered now, held, or discarded.
  template <typename Deliver>
  void offer(const ClaimRoster& roster, std::uint64_t token, V v, Clock::time_point now,
             Deliver&& deliver) {
    switch (roster.verdict(token)) {
      case Verdict::kAccept:
        deliver(v);
        return;
      case Verdict::kDrop:
        ++discarded_;
        return;
      case Verdict::kHold:
        held_.push_back({token, now, std::move(v)});
        if (held_.size() > limit_) {
          held_.pop_front();
          ++discarded_;
        }
        return;
    }
  }
  //! After the roster changed (or time passed): delivers what it now accepts, discards what it
  //! drops and what is too old, keeps the rest (in order).
  template <typename Deliver>
  void release(const ClaimRoster& roster, Clock::time_point now, Deliver&& deliver) {
    std::deque<Held> keep;
    for (Held& h : held_) {
      switch (roster.verdict(h.token)) {
        case Verdict::kAccept:
          deliver(h.value);
          break;
        case Verdict::kDrop:
          ++discarded_;
          break;
        case Verdict::kHold:
          if (now - h.arrived > max_age_) {
            ++discarded_;
          } else {
            keep.push_back(std::move(h));
          }
          break;
      }
    }
    held_ = std::move(keep);
  }
  std::size_t held() const { return held_.size(); }
  //! Samples thrown away: from an owner not followed, too old, or over the limit.
  std::uint64_t discarded() const { return discarded_; }

 private:
  struct Held {
    std::uint64_t token;
    Clock::time_point arrived;
    V value;
  };
  std::size_t limit_;
  std::chrono::milliseconds max_age_;
  std::deque<Held> held_;
  std::uint64_t discarded_ = 0;
};

}  // namespace pom::node
