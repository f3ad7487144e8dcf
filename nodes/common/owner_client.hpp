#pragma once
// A writer's side of the protocol with the memory owner (docs/protocol.md): updates go out one
// at a time in the order given; each waits for its ack; an update without an ack after
// `resend_after` is written again (the owner may have restarted; update ids make a resend
// harmless), and so is one the owner could not store (ACK_STORE_FAILED). A writer that reads
// its own writes waits for settled(view) before it computes the next update. Acks are taken
// only from the owner the node follows (claim.hpp): OwnerAcks.

#include <chrono>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "claim_topic.hpp"
#include "dds.hpp"
#include "pom.h"
#include "pom/memory/memory_update.hpp"

namespace pom::node {

class NodeContext;
class MemoryView;

//! What the owner did with an update (the IDL's AckStatus).
enum class AckStatus : std::uint8_t { kApplied, kDuplicate, kRejected, kStoreFailed, kSkipped };
const char* to_string(AckStatus s);

struct Ack {
  std::uint64_t owner = 0;  //!< the token of the owner that answered
  std::string update_id;
  Role role = Role::kReid;
  FrameId frame_id = -1;
  StampNs stamp = 0;
  AckStatus status = AckStatus::kApplied;
  std::string reason;
  std::uint64_t version = 0;
  std::vector<ObjectId> changed, removed;
  //! Applied now or before.
  bool applied() const { return status == AckStatus::kApplied || status == AckStatus::kDuplicate; }
  //! Nothing was applied for its frame and nothing will be: refused, or passed on by a writer
  //! because an upstream stage refused the frame.
  bool rejected() const { return status == AckStatus::kRejected || status == AckStatus::kSkipped; }
};
Ack from_msg(const pom_msgs_UpdateAck& m);

//! pom/update_ack as the owner the node follows publishes it: acks of another owner are held
//! until the roster of pom/owner places it, or dropped (claim.hpp).
class OwnerAcks {
 public:
  OwnerAcks(Reader<pom_msgs_UpdateAck> reader, ClaimWatcher& owners);
  //! Calls on_ack for every ack of the followed owner, in arrival order.
  void take(const std::function<void(const Ack&)>& on_ack);
  dds_entity_t reader() const { return reader_.get(); }

 private:
  Reader<pom_msgs_UpdateAck> reader_;
  ClaimWatcher& owners_;
  HeldSamples<Ack> held_;
};

class OwnerClient {
 public:
  //! Makes the writer of role `role`'s update topic (update_topic: pom/memory_update/<role>)
  //! and the reader of pom/update_ack on `ctx`.
  OwnerClient(NodeContext& ctx, Role role, std::chrono::milliseconds resend_after);

  //! Queues `u` (for frame `frame` with stamp `stamp`); written now when nothing is in flight.
  //! Throws std::logic_error when `u` is not of this client's role.
  void send(MemoryUpdate u, FrameId frame, StampNs stamp);
  //! Queues a skip for frame `frame`: no update, and why (an upstream stage rejected the
  //! frame); the owner acks it ACK_SKIPPED, so that whoever waits for this writer's ack of the
  //! frame moves on. Its id is make_update_id(role, frame, stamp).
  void skip(FrameId frame, StampNs stamp, const std::string& why);
  //! Takes the acks that arrived. The ack of the update in flight completes it (a rejection is
  //! counted in Health and logged; a store failure keeps it in flight, to be resent) and the
  //! next queued update is written. Every ack, ours or not, is passed to `observer` if given.
  void poll(const std::function<void(const Ack&)>& observer = {});
  //! Writes the update in flight again when its ack is overdue.
  void resend_if_due();
  //! Writes the last completed update again (nothing when there is none or one is in flight):
  //! the owner answers it as a duplicate with the first ack's content, for a reader of
  //! pom/update_ack that missed that ack.
  void repeat_last();

  bool in_flight() const { return !queue_.empty(); }
  //! The ack of the last completed update (none before the first).
  const std::optional<Ack>& last_ack() const { return last_ack_; }
  //! Nothing in flight, and `view` holds what the last acked update changed.
  bool settled(const MemoryView& view) const;

 private:
  struct Pending {
    MemoryUpdate update;
    FrameId frame = -1;
    StampNs stamp = 0;
  };
  void write_head();
  void write(const Pending& p);

  NodeContext& ctx_;
  Role role_;
  std::chrono::milliseconds resend_after_;
  Writer<pom_msgs_MemoryUpdate> writer_;
  OwnerAcks acks_;
  std::deque<Pending> queue_;  //!< front: in flight
  std::chrono::steady_clock::time_point sent_at_;
  std::optional<Ack> last_ack_;
  std::optional<Pending> last_done_;  //!< the update last_ack_ answered
};

}  // namespace pom::node
