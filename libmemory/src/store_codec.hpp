#pragma once
// Private to the object store: how entries, features and frame records become rows and come
// back (float32 blobs, text columns, the row layout of load()'s queries).

#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <vector>

#include "pom/memory/memory.hpp"

namespace pom {
namespace store {

class Row;

//! The feature slots of object_features, in the order obj_feat, dino_feat, ctx_feat.
constexpr const char* kSlotNames[3] = {"obj", "dino", "ctx"};

//! Little-endian float32, whatever the host order, so files move between machines.
void encode_floats(const std::vector<float>& v, std::vector<unsigned char>& out);
//! The `dim` float32 values of a blob of `bytes` bytes; throws StoreError (naming `where`) when
//! the sizes disagree.
std::vector<float> decode_floats(const void* data, int bytes, std::int64_t dim,
                                 const std::string& where);
//! Column `i` of the current row as text ("" for NULL).
std::string column_string(sqlite3_stmt* s, int i);
//! The shortest of %.15g / %.17g that reads back as the same double.
std::string real_text(double v);

//! The Objects columns of load() (object_id, category, volume), by object_id.
extern const char* const kObjectSelectSql;
//! An entry with its id and category from a row of kObjectSelectSql (checked, named).
ObjectEntry read_object_row(Row& r);
//! The object_details columns of load(), by object_id (column 0).
extern const char* const kDetailsSelectSql;
//! The rest of `e` (but votes, features and relations) from a row of kDetailsSelectSql, checked:
//! typed columns, a finite box with min <= max, known STATE and status, revision <=
//! `memory_version` and reid_revision <= revision.
void read_details_row(Row& r, ObjectEntry& e, std::uint64_t memory_version);
//! The feature of `e` for a slot name of object_features; nullptr for an unknown slot.
Feature* feature_slot(ObjectEntry& e, const std::string& slot);
//! The columns of load()'s frames query, in this order.
extern const char* const kFrameSelectSql;
//! A frame record from a row of kFrameSelectSql (without visible ids and observations), checked
//! and named.
FrameRecord read_frame_row(Row& r);
//! The columns of load()'s actions query, in this order (rowid last).
extern const char* const kActionSelectSql;
//! An action from a row of kActionSelectSql, checked and named.
ActionRecord read_action_row(Row& r);
//! The JSON array text of object_ids ("[3,7]").
std::string ids_json(const std::vector<ObjectId>& ids);
//! The whole memory in `db` (ObjectStore::load, StoreReader::load), in one read transaction.
MemorySnapshot load_snapshot(sqlite3* db, const std::string& path);

}  // namespace store
}  // namespace pom
