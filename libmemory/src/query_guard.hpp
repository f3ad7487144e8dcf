#pragma once
// Private to the object store: the sandbox of query() (the query_db tool). A query runs under
// an authorizer that refuses anything but reading, with a time limit and a row cap.

#include <sqlite3.h>

#include <cstddef>
#include <string>
#include <vector>

namespace pom {
namespace store {

//! Runs `sql` on `db` if it is one read-only statement, and returns the rows as text (the first
//! row holds the column names). Refuses anything else with InputError; stops with InputError
//! after `max_seconds`; after `max_rows` rows adds one row with a note in its first cell.
std::vector<std::vector<std::string>> run_read_only_query(sqlite3* db, const std::string& sql,
                                                          std::size_t max_rows, double max_seconds);

}  // namespace store
}  // namespace pom
