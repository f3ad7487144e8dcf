#pragma once
// Claims over DDS (claim.hpp has the rules): a watcher of a claim topic (pom/owner, pom/source)
// that keeps its roster, and this process's own claim. The topics are transient-local, one
// instance per claimant: a process that starts receives every claim alive on the domain, and a
// claim goes away when its process disposes it on exit or its lease expires (config/dds.xml:
// 2 s).

#include <chrono>
#include <string>

#include "claim.hpp"
#include "dds.hpp"
#include "pom.h"

namespace pom::node {

//! The claims announced on one claim topic, as a roster.
class ClaimWatcher {
 public:
  ClaimWatcher(const Participant& p, const char* topic);
  //! Takes the pending announcements. Returns true when the roster changed.
  bool poll();
  const ClaimRoster& roster() const { return roster_; }
  const Topic& topic() const { return topic_; }
  dds_entity_t reader() const { return reader_.get(); }

 private:
  Topic topic_;
  Reader<pom_msgs_Claim> reader_;
  ClaimRoster roster_;
};

//! This process's claim: announced as claiming on construction, serving after serve(),
//! disposed on destruction. `what` names the role in messages ("memory owner", "replay").
class Claimant {
 public:
  Claimant(const Participant& p, const char* topic, std::string what, std::string resource);
  ~Claimant();
  Claimant(const Claimant&) = delete;
  Claimant& operator=(const Claimant&) = delete;

  //! Waits until `window` has passed since the announcement (discovery brings the claims
  //! already there, transient-local), or a stop is requested. Throws ClaimRefused naming the
  //! rival when a claim that precedes this one is alive.
  void settle(std::chrono::milliseconds window);
  //! Announces this claim as serving.
  void serve();
  //! While serving: throws ClaimRefused when a serving claim that precedes this one appeared
  //! (two claimants that did not see each other within their windows: the later one gives way).
  void check();

  const ClaimInfo& info() const { return self_; }
  std::uint64_t token() const { return self_.token; }
  ClaimWatcher& watcher() { return watcher_; }

 private:
  void write();
  void refuse_if_preceded();
  ClaimWatcher watcher_;
  Writer<pom_msgs_Claim> writer_;
  std::string what_;
  int domain_;
  ClaimInfo self_;
  std::chrono::steady_clock::time_point announced_;
};

//! A random non-zero token (zero means "no owner" in a sample).
std::uint64_t random_token();

}  // namespace pom::node
