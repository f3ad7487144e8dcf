// The loader of the store (ObjectStore::load, StoreReader::load) and the rules it checks on the
// way (docs/protocol.md, What the store checks on load): every column has the type the schema
// gives it, boxes are finite with min <= max, names are known and within their bounds, blobs
// hold what their dim says, references point at rows that exist, and the versions agree with
// meta.memory_version. A rule broken is a StoreCorrupt naming the table, the row and the column;
// nothing is repaired and nothing half-loaded is returned.

#include <sqlite3.h>

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pom/memory/errors.hpp"
#include "pom/memory/history.hpp"
#include "pom/memory/limits.hpp"
#include "pom/memory/memory_update.hpp"
#include "statement_cache.hpp"
#include "store_codec.hpp"
#include "store_row.hpp"

namespace pom {
namespace store {
namespace {

constexpr std::int64_t kInt64Max = std::numeric_limits<std::int64_t>::max();
constexpr std::size_t kAnyLength = std::string::npos;

// One load: the read transaction's statements, the snapshot being filled and its indexes.
class Loader {
 public:
  Loader(sqlite3* db, const std::string& path)
      : db_(db), path_(path), where_(prefix(path) + "load") {}

  MemorySnapshot run() {
    read_meta();
    read_objects();
    read_details();
    read_votes();
    read_features();
    read_relations();
    read_frames();
    read_visibility();
    read_observations();
    read_history();
    read_actions();
    read_applied_updates();
    read_refused_updates();
    return std::move(out_);
  }

 private:
  // Steps through `sql`; `row(r)` for each row of `table`.
  template <typename F>
  void each(const char* sql, const char* table, F row) {
    Stmt st = prepare(db_, path_, sql);
    Row r(st.get(), where_, table);
    for (;;) {
      const int rc = sqlite3_step(st.get());
      if (rc == SQLITE_DONE) return;
      if (rc != SQLITE_ROW) throw StoreError(where_ + ": " + table + ": " + sqlite3_errmsg(db_));
      r.name("");
      row(r);
    }
  }

  // The entry of the object id in column `col`, which must be in Objects.
  ObjectEntry& entry_of(const Row& r, int col) {
    const ObjectId id = r.integer(col);
    const auto it = index_.find(id);
    if (it == index_.end()) r.fail(col, "object " + std::to_string(id) + " is not in Objects");
    return out_.entries[it->second];
  }
  // The entry a row of an object's own table (column 0: its id) belongs to; names the row.
  ObjectEntry& owner_of(Row& r) {
    ObjectEntry& e = entry_of(r, 0);
    r.name("object " + std::to_string(e.id));
    return e;
  }

  // The position in out_.frames of the frame id in column `col`, which must be in frames.
  std::size_t frame_of(const Row& r, int col) const {
    const FrameId id = r.integer(col);
    const auto it =
        std::lower_bound(out_.frames.begin(), out_.frames.end(), id,
                         [](const FrameRecord& f, FrameId v) { return f.frame_id < v; });
    if (it == out_.frames.end() || it->frame_id != id) {
      r.fail(col, "frame " + std::to_string(id) + " is not in frames");
    }
    return std::size_t(it - out_.frames.begin());
  }

  // memory_version and next_id: decimal integers, both present (schema_version was checked
  // when the store was opened).
  void read_meta() {
    std::optional<std::uint64_t> version;
    std::optional<std::int64_t> next_id;
    each("SELECT key, value FROM meta ORDER BY key", "meta", [&](Row& r) {
      const std::string key = r.text(0);
      r.name("key '" + key + "'");
      if (key != "memory_version" && key != "next_id") return;
      const std::string value = r.text(1);
      std::uint64_t v = 0;
      const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
      if (value.empty() || ec != std::errc() || end != value.data() + value.size() ||
          (key == "next_id" && v > std::uint64_t(kInt64Max))) {
        r.fail(1, "'" + value + "' is not a non-negative integer");
      }
      if (key == "memory_version") version = v;
      if (key == "next_id") next_id = std::int64_t(v);
    });
    if (!version || !next_id) {
      throw StoreCorrupt(where_ + ": table meta: no " + (version ? "next_id" : "memory_version") +
                         " row");
    }
    out_.version = *version;
    out_.next_id = *next_id;
  }

  void read_objects() {
    each(kObjectSelectSql, "Objects", [&](Row& r) {
      ObjectEntry e = read_object_row(r);
      if (e.id < 0) r.fail(0, "an object id is not negative");
      index_[e.id] = out_.entries.size();
      out_.entries.push_back(std::move(e));
    });
  }

  void read_details() {
    std::vector<bool> found(out_.entries.size(), false);
    each(kDetailsSelectSql, "object_details", [&](Row& r) {
      ObjectEntry& e = owner_of(r);
      read_details_row(r, e, out_.version);
      found[index_.at(e.id)] = true;
    });
    for (std::size_t i = 0; i < found.size(); ++i) {
      if (!found[i]) {
        throw StoreCorrupt(where_ + ": table object_details: no row for object " +
                           std::to_string(out_.entries[i].id) + " of Objects");
      }
    }
  }

  void read_votes() {
    each(
        "SELECT object_id, category, votes FROM object_category_votes ORDER BY object_id, "
        "category",
        "object_category_votes", [&](Row& r) {
          ObjectEntry& e = owner_of(r);
          const std::string category = r.name_text(1, kMaxCategoryBytes);
          e.category_votes[category] = int(r.integer(2, 1, std::numeric_limits<int>::max()));
        });
  }

  void read_features() {
    each("SELECT object_id, slot, model, dim, data FROM object_features ORDER BY object_id, slot",
         "object_features", [&](Row& r) {
           ObjectEntry& e = entry_of(r, 0);
           const std::string slot = r.text(1);
           r.name("object " + std::to_string(e.id) + " slot '" + slot + "'");
           Feature* f = feature_slot(e, slot);
           if (f == nullptr) r.fail(1, "'" + slot + "' is not a slot (obj, dino, ctx)");
           f->model = r.name_text(2, kAnyLength);
           f->values = r.floats(4, 3);
         });
  }

  void read_relations() {
    each(
        "SELECT object_id, relation, other_id FROM object_relations "
        "ORDER BY object_id, relation, other_id",
        "object_relations", [&](Row& r) {
          ObjectEntry& e = owner_of(r);
          const Relation rel =
              r.parsed(1, [](const std::string& t) { return relation_from_string(t); });
          const ObjectId other = entry_of(r, 2).id;
          if (other == e.id) r.fail(2, "an object does not relate to itself");
          e.related.push_back({rel, other});
        });
    for (ObjectEntry& e : out_.entries) std::sort(e.related.begin(), e.related.end());
  }

  void read_frames() {
    each(kFrameSelectSql, "frames", [&](Row& r) { out_.frames.push_back(read_frame_row(r)); });
  }

  // Objects_Frames: both ids exist (the store re-points rows on merges, deletes them on removals).
  void read_visibility() {
    each("SELECT object_id, frame_id FROM Objects_Frames ORDER BY frame_id, object_id",
         "Objects_Frames", [&](Row& r) {
           r.name("row (object " + r.id_text(0) + ", frame " + r.id_text(1) + ")");
           const ObjectId id = entry_of(r, 0).id;
           out_.frames[frame_of(r, 1)].visible_ids.push_back(id);
         });
  }

  void read_observations() {
    each(
        "SELECT frame_id, detection, object_id FROM frame_observations "
        "ORDER BY frame_id, detection",
        "frame_observations", [&](Row& r) {
          r.name("row (frame " + r.id_text(0) + ", detection " + r.id_text(1) + ")");
          FrameRecord& f = out_.frames[frame_of(r, 0)];
          const int detection =
              int(r.integer(1, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
          f.observations.push_back({detection, entry_of(r, 2).id});
        });
  }

  // In the order they were written (rowid), which is the order they were made. The object may
  // have been removed since: history outlives it.
  void read_history() {
    each(
        "SELECT object_id, field, frame_id, stamp_ns, value, rowid FROM object_history "
        "ORDER BY rowid",
        "object_history", [&](Row& r) {
          r.name("rowid " + r.id_text(5));
          HistoryEvent h;
          h.object_id = r.integer(0);
          h.field = r.parsed(1, [](const std::string& t) { return history_field_from_string(t); });
          h.frame = r.integer(2);
          h.stamp = r.integer(3);
          h.value = r.text(4);
          out_.history.push_back(std::move(h));
        });
  }

  void read_actions() {
    // A read-only reader may open a version 2 store, which has no action buffer.
    Stmt has = prepare(db_, path_,
                       "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'actions'");
    if (sqlite3_step(has.get()) != SQLITE_ROW) return;
    each(kActionSelectSql, "actions", [&](Row& r) { out_.actions.push_back(read_action_row(r)); });
  }

  // No applied update is recorded above meta.memory_version. (Their number says nothing: an
  // update with nothing to change is recorded at the current version without a new one, so two
  // writers on one file cannot be told from the rows; the writer's lock, StoreLock, prevents
  // them.)
  void read_applied_updates() {
    each("SELECT update_id, version, rowid FROM applied_updates ORDER BY version, rowid",
         "applied_updates", [&](Row& r) {
           r.name("rowid " + r.id_text(2));
           const std::string id = r.name_text(0, kAnyLength);
           r.name("rowid " + r.id_text(2) + " (update '" + id + "')");
           const auto version = std::uint64_t(r.integer(1, 0, kInt64Max));
           if (version > out_.version) {
             r.fail(1, std::to_string(version) + " is above meta.memory_version " +
                           std::to_string(out_.version));
           }
           out_.applied_update_ids.push_back(id);
         });
  }

  // A refused id was never applied (Memory::prepare refuses it again, so it cannot be later).
  void read_refused_updates() {
    // A read-only reader may open a store made before the table.
    Stmt has =
        prepare(db_, path_,
                "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'refused_updates'");
    if (sqlite3_step(has.get()) != SQLITE_ROW) return;
    each(
        "SELECT r.update_id, r.reason, r.rowid, a.update_id IS NOT NULL FROM refused_updates r "
        "LEFT JOIN applied_updates a ON a.update_id = r.update_id ORDER BY r.rowid",
        "refused_updates", [&](Row& r) {
          r.name("rowid " + r.id_text(2));
          std::string id = r.name_text(0, kAnyLength);
          r.name("rowid " + r.id_text(2) + " (update '" + id + "')");
          if (r.integer(3) != 0) r.fail(0, "is also in applied_updates");
          std::string reason = r.text(1);
          if (reason.size() > kMaxRefusalReason) {
            r.fail(1, "is " + std::to_string(reason.size()) + " bytes, more than " +
                          std::to_string(kMaxRefusalReason));
          }
          out_.refused_updates.emplace_back(std::move(id), std::move(reason));
        });
  }

  sqlite3* db_;
  const std::string& path_;
  const std::string where_;
  MemorySnapshot out_;
  std::map<ObjectId, std::size_t> index_;  // object id -> position in out_.entries
};

}  // namespace

MemorySnapshot load_snapshot(sqlite3* db, const std::string& path) {
  // One read transaction, so that the snapshot is of one commit.
  exec(db, path, "BEGIN");
  struct EndRead {
    sqlite3* db;
    ~EndRead() {
      if (!sqlite3_get_autocommit(db)) sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr);
    }
  } end_read{db};
  return Loader(db, path).run();
}

}  // namespace store
}  // namespace pom
