#pragma once
// What both replays (a dataset folder, a recording) share: the claim of the domain as its one
// sensor source (pom/source: a second replay on the domain refuses to start, naming the first),
// and the acks a lossless replay paces on (pom/update_ack of the owner it follows, of one
// role), with the frames the pipeline refused counted and their reasons logged.

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "claim_topic.hpp"
#include "owner_client.hpp"

namespace pom::node {

//! Exit code of a replay that another replay's claim refused (as a node's, runner.hpp).
constexpr int kReplayRefused = 5;

//! Claims pom/source for `resource` (the recording or dataset, made absolute). Call settle()
//! on the result before the first sample: it throws ClaimRefused naming the replay that holds
//! the domain.
std::unique_ptr<Claimant> claim_source(const Participant& p, const std::string& resource);

//! The acks of role `role` from the owner this replay follows.
class PaceAcks {
 public:
  PaceAcks(const Participant& p, Role role);
  dds_entity_t reader() const { return acks_.reader(); }
  //! True once a memory owner serves the domain (its claim on pom/owner) and a writer of
  //! pom/update_ack is matched (an ack written before would be lost).
  bool owner_serving();
  //! Waits (until a stop request or `timeout`) for owner_serving(); logs when it is not, so
  //! that a lossless replay goes on knowing its first acks may be lost.
  void wait_for_owner(std::chrono::duration<double> timeout);
  //! Calls on_ack for every ack of the pacing role; a refused or skipped frame is counted and
  //! its reason logged first.
  void take(const std::function<void(const Ack&)>& on_ack);
  std::size_t rejected() const { return rejected_; }

 private:
  ClaimWatcher owners_;
  Topic topic_;
  OwnerAcks acks_;
  Role role_;
  std::size_t rejected_ = 0;
};

//! The p-quantile of `v` (0 for none).
double percentile(std::vector<double> v, double p);

}  // namespace pom::node
