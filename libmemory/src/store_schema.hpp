#pragma once
// Private to the object store: the schema (the paper's two tables plus POM's own) and the
// check that an existing file is a POM store of this schema version.

#include <sqlite3.h>

#include <string>

namespace pom {
namespace store {

//! Creates the schema in an empty database (and switches it to WAL), or checks that a database
//! with tables is a complete POM store of `schema_version`. Throws StoreError naming `path`.
//! Touches nothing in a file that is not POM's.
void open_schema(sqlite3* db, const std::string& path, int schema_version);

}  // namespace store
}  // namespace pom
