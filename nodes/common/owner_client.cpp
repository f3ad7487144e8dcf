#include "owner_client.hpp"

#include <stdexcept>

#include "convert.hpp"
#include "pipeline.hpp"
#include "runner.hpp"

namespace pom::node {

const char* to_string(AckStatus s) {
  switch (s) {
    case AckStatus::kApplied:
      return "applied";
    case AckStatus::kDuplicate:
      return "duplicate";
    case AckStatus::kRejected:
      return "rejected";
    case AckStatus::kStoreFailed:
      return "store failed";
    case AckStatus::kSkipped:
      return "skipped";
  }
  return "?";
}

Ack from_msg(const pom_msgs_UpdateAck& m) {
  Ack a;
  a.owner = m.owner;
  a.update_id = str(m.update_id);
  a.role = Role(m.role <= 2 ? m.role : 0);
  a.frame_id = m.frame_id;
  a.stamp = m.stamp_ns;
  // An unknown status (a newer owner) is treated as a rejection: never as applied.
  a.status = m.status <= pom_msgs_ACK_SKIPPED ? AckStatus(m.status) : AckStatus::kRejected;
  a.reason = str(m.reason);
  a.version = m.memory_version;
  a.changed.assign(m.changed._buffer, m.changed._buffer + m.changed._length);
  a.removed.assign(m.removed._buffer, m.removed._buffer + m.removed._length);
  return a;
}

OwnerAcks::OwnerAcks(Reader<pom_msgs_UpdateAck> reader, ClaimWatcher& owners)
    : reader_(std::move(reader)), owners_(owners) {}

void OwnerAcks::take(const std::function<void(const Ack&)>& on_ack) {
  const auto now = std::chrono::steady_clock::now();
  owners_.poll();
  held_.release(owners_.roster(), now, on_ack);
  reader_.take([&](const pom_msgs_UpdateAck& m, const dds_sample_info_t&) {
    held_.offer(owners_.roster(), m.owner, from_msg(m), now, on_ack);
  });
}

OwnerClient::OwnerClient(NodeContext& ctx, Role role, std::chrono::milliseconds resend_after)
    : ctx_(ctx),
      role_(role),
      resend_after_(resend_after),
      writer_(ctx.writer<pom_msgs_MemoryUpdate>(update_topic(role))),
      acks_(ctx.reader<pom_msgs_UpdateAck>(topics::kUpdateAck), ctx.owners()) {}

void OwnerClient::send(MemoryUpdate u, FrameId frame, StampNs stamp) {
  if (u.role != role_) {
    throw std::logic_error("an update of role " + std::string(to_string(u.role)) +
                           " given to the owner client of role " + std::string(to_string(role_)));
  }
  queue_.push_back({std::move(u), frame, stamp});
  if (queue_.size() == 1) write_head();
}

void OwnerClient::skip(FrameId frame, StampNs stamp, const std::string& why) {
  MemoryUpdate u;
  u.update_id = make_update_id(role_, frame, stamp);
  u.role = role_;
  u.skip_reason = why.empty() ? "skipped" : why;
  send(std::move(u), frame, stamp);
}

void OwnerClient::write_head() {
  write(queue_.front());
  sent_at_ = std::chrono::steady_clock::now();
}

void OwnerClient::repeat_last() {
  if (!queue_.empty() || !last_done_) return;
  ctx_.log("writing " + last_done_->update.update_id + " again for a reader of its ack");
  write(*last_done_);
}

void OwnerClient::write(const Pending& p) {
  Msg<pom_msgs_MemoryUpdate> m(&pom_msgs_MemoryUpdate_desc);
  to_msg(p.update, p.frame, p.stamp, *m);
  writer_.write(*m);
}

void OwnerClient::poll(const std::function<void(const Ack&)>& observer) {
  acks_.take([&](const Ack& a) {
    if (!queue_.empty() && a.update_id == queue_.front().update.update_id) {
      if (a.status == AckStatus::kStoreFailed) {
        ctx_.health().rejected(a.reason);
        ctx_.log("update " + a.update_id + " not stored (" + a.reason + "), will resend");
      } else {
        if (a.status == AckStatus::kRejected) {
          ctx_.health().rejected(a.reason);
          ctx_.log("update " + a.update_id + " rejected: " + a.reason);
        }
        last_done_ = std::move(queue_.front());
        queue_.pop_front();
        last_ack_ = a;
        if (!queue_.empty()) write_head();
      }
    }
    if (observer) observer(a);
  });
}

void OwnerClient::resend_if_due() {
  if (queue_.empty() || std::chrono::steady_clock::now() - sent_at_ <= resend_after_) return;
  // No ack: the owner may have restarted. Updates are idempotent by id, so resend.
  ctx_.log("no ack for " + queue_.front().update.update_id + ", sending it again");
  write_head();
}

bool OwnerClient::settled(const MemoryView& view) const {
  if (!queue_.empty()) return false;
  return !last_ack_ || view.caught_up(last_ack_->version, last_ack_->changed, last_ack_->removed);
}

}  // namespace pom::node
