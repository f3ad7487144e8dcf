#pragma once
// pom_memory_owner: the single writer of the memory (docs/protocol.md). Applies MemoryUpdates
// in one total order, all or nothing, in one SQLite transaction each; publishes the changed
// entries on the keyed transient-local pom/object topic (dispose on removal), the frame
// records, and an UpdateAck for every update. On start it reloads the database and republishes.
// It is the only owner of its domain: it claims pom/owner first and refuses to start (exit 5,
// naming the other) when another owner holds the domain (claim.hpp); its samples carry its
// claim's token, and readers take only those of the owner they follow.

#include <array>
#include <filesystem>

#include "claim_topic.hpp"
#include "convert.hpp"
#include "pom/memory/errors.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/object_store.hpp"
#include "runner.hpp"

namespace pom::node {

class MemoryOwner : public Node {
 public:
  struct Options {
    std::string db;       //!< the SQLite file of the memory
    int claim_ms = 1000;  //!< listen this long on pom/owner for another owner before serving
  };
  static void declare(options::OptionSet& set, Options& o) {
    set.add("db", o.db, "SQLite file of the memory (created when missing)");
    set.add("claim_ms", o.claim_ms,
            "listen this long (ms) on pom/owner for another owner of the domain before serving")
        ->check(CLI::Range(0, 60000));
    set.check([&o] {
      if (o.db.empty()) throw options::OptionError("--db is required");
    });
  }

  MemoryOwner(NodeContext& ctx, const Options& o)
      : ctx_(ctx),
        claim_(claim_domain(ctx, o)),
        store_(o.db),
        updates_{ctx.reader<pom_msgs_MemoryUpdate>(update_topic(Role::kReid)),
                 ctx.reader<pom_msgs_MemoryUpdate>(update_topic(Role::kRelations)),
                 ctx.reader<pom_msgs_MemoryUpdate>(update_topic(Role::kState))},
        acks_(ctx.writer<pom_msgs_UpdateAck>(topics::kUpdateAck)),
        objects_(ctx.writer<pom_msgs_ObjectEntry>(topics::kObject)),
        records_(ctx.writer<pom_msgs_FrameRecord>(topics::kFrameRecord)) {
    memory_.load(store_.load());
    claim_->serve();
    for (const auto& [id, e] : memory_.entries()) publish_entry(e, memory_.version());
    ctx.health().set_memory_version(memory_.version());
    ctx.log("serving " + std::to_string(memory_.size()) + " objects at version " +
            std::to_string(memory_.version()) + " from " + o.db + " on domain " +
            std::to_string(ctx.options().domain));
  }

  void spin_once() override {
    claim_->check();  // another owner that precedes this one: give way (exit 5)
    for (std::size_t r = 0; r < updates_.size(); ++r) {
      updates_[r].take(
          [&](const pom_msgs_MemoryUpdate& m, const dds_sample_info_t&) { apply(m, Role(r)); });
    }
  }

  void on_stop() override { ctx_.log("stopping at version " + std::to_string(memory_.version())); }

 private:
  //! Claims pom/owner: announces this owner, listens for claim_ms, and throws ClaimRefused
  //! naming another owner that holds the domain (before the database is even opened).
  static std::unique_ptr<Claimant> claim_domain(NodeContext& ctx, const Options& o) {
    auto claim = std::make_unique<Claimant>(ctx.participant(), topics::kOwner, "memory owner",
                                            std::filesystem::absolute(o.db).string());
    claim->settle(std::chrono::milliseconds(o.claim_ms));
    return claim;
  }

  //! Applies update `m` read on the update topic of role `topic`.
  void apply(const pom_msgs_MemoryUpdate& m, Role topic) {
    const auto t0 = std::chrono::steady_clock::now();
    Msg<pom_msgs_UpdateAck> ack(&pom_msgs_UpdateAck_desc);
    ack->owner = claim_->token();
    ack->update_id = dup(str(m.update_id));
    ack->role = m.role;
    ack->frame_id = m.frame_id;
    ack->stamp_ns = m.stamp_ns;
    ack->reason = dup("");
    ack->memory_version = memory_.version();  // an applied update or a repeated ack says its own
    try {
      // The topic is what DDS Security grants a writer (docs/security.md); the role field is
      // data anyone on that topic could set.
      if (m.role != std::uint8_t(topic)) {
        const std::string role =
            m.role <= 2 ? std::string(to_string(Role(m.role))) : "#" + std::to_string(m.role);
        throw InputError("an update of role " + role + " on " + update_topic(topic) +
                         ": each role writes only its own topic");
      }
      ack->status = commit(from_msg(m), *ack);
    } catch (const StoreError& e) {  // valid, not persisted: the writer resends
      refuse(*ack, pom_msgs_ACK_STORE_FAILED, e.what());
    } catch (const std::exception& e) {  // InputError, UpdateRejected
      refuse(*ack, pom_msgs_ACK_REJECTED, e.what());
      // The same id again (a resend, a second lap of a recording) is refused the same way,
      // also after a restart.
      remember_refusal(str(m.update_id), e.what());
    }
    acks_.write(*ack);
    ctx_.health().set_memory_version(memory_.version());
    ctx_.health().processed(since_ms(t0));
  }

  //! Applies `u` (store first: it throws before the memory changes) and publishes what
  //! changed; fills the ack's assigned, changed and removed ids.
  pom_msgs_AckStatus commit(const MemoryUpdate& u, pom_msgs_UpdateAck& ack) {
    if (!u.skip_reason.empty()) {  // a writer passes a refused frame on: nothing to apply
      dds_free(ack.reason);
      ack.reason = dup(u.skip_reason);
      return pom_msgs_ACK_SKIPPED;
    }
    // An update with nothing to change (no relation changed, no action decided) is recorded
    // without a new version, so that the same id again is a duplicate (Memory::prepare).
    const PreparedUpdate prepared = memory_.prepare(u);
    if (prepared.duplicate) {
      // A resend is answered with what its first ack said, when this owner still holds it: a
      // reader that missed the first ack (relations matched late, the writer restarted) learns
      // from the second what changed, at the version it changed.
      if (const ApplyResult* first = recent_.find(u.update_id)) {
        to_msg(*first, ack);
        ack.memory_version = first->version;
      }
      return pom_msgs_ACK_DUPLICATE;
    }
    store_.commit(prepared);
    const ApplyResult r = memory_.commit(prepared);
    recent_.add(u.update_id, r);
    for (ObjectId id : r.changed) publish_entry(*memory_.find(id), r.version);
    for (ObjectId id : r.removed) {
      Msg<pom_msgs_ObjectEntry> key(&pom_msgs_ObjectEntry_desc);
      to_msg(ObjectEntry{}, r.version, *key);
      key->owner = claim_->token();
      key->id = id;
      objects_.dispose(*key);
    }
    if (prepared.frame) {
      Msg<pom_msgs_FrameRecord> rec(&pom_msgs_FrameRecord_desc);
      to_msg(*prepared.frame, *rec);
      records_.write(*rec);
    }
    to_msg(r, ack);
    ack.memory_version = r.version;
    return pom_msgs_ACK_APPLIED;
  }

  void refuse(pom_msgs_UpdateAck& ack, pom_msgs_AckStatus status, const std::string& why) {
    ack.status = status;
    dds_free(ack.reason);
    ack.reason = dup(why);
    ctx_.health().rejected(why);
    ctx_.log(std::string(status == pom_msgs_ACK_STORE_FAILED ? "could not store" : "rejected") +
             " update '" + str(ack.update_id) + "': " + why);
  }

  void remember_refusal(const std::string& update_id, const std::string& why) {
    if (update_id.empty() || memory_.was_applied(update_id)) return;
    memory_.remember_rejection(update_id, why);
    try {
      store_.refuse(update_id, why);
    } catch (const StoreError& e) {  // the refusal holds until a restart
      ctx_.health().rejected(e.what());
      ctx_.log(std::string("could not record the refusal: ") + e.what());
    }
  }

  void publish_entry(const ObjectEntry& e, std::uint64_t version) {
    Msg<pom_msgs_ObjectEntry> m(&pom_msgs_ObjectEntry_desc);
    to_msg(e, version, *m);
    m->owner = claim_->token();
    objects_.write(*m);
  }

  NodeContext& ctx_;
  std::unique_ptr<Claimant> claim_;  //!< first: nothing is opened before the claim holds
  ObjectStore store_;
  Memory memory_;
  std::array<Reader<pom_msgs_MemoryUpdate>, 3> updates_;  //!< indexed by Role
  Writer<pom_msgs_UpdateAck> acks_;
  Writer<pom_msgs_ObjectEntry> objects_;
  Writer<pom_msgs_FrameRecord> records_;
  //! What the last 1,024 applied updates changed, by update id: a duplicate's ack repeats it.
  BoundedMap<std::string, ApplyResult> recent_{1024};
};

}  // namespace pom::node
