#pragma once
// Private to the object store: the columns of one row, read with their types checked, for the
// loader (docs/protocol.md, What the store checks on load). SQLite keeps whatever a column is
// given -- a TEXT in a REAL column, an infinite REAL, a NULL where no NOT NULL forbids it -- and
// sqlite3_column_double would turn 'abc' into 0.0 without a word. Every rule a value breaks is a
// StoreCorrupt naming the store, the table, the row and the column.

#include <sqlite3.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "pom/memory/errors.hpp"

namespace pom {
namespace store {

class Row {
 public:
  //! The rows of `table` that `s` steps through; messages start with `where`.
  Row(sqlite3_stmt* s, std::string where, std::string table)
      : s_(s), where_(std::move(where)), table_(std::move(table)) {}
  //! Names the current row in messages: "object 12", "frame 7", "rowid 3".
  void name(std::string row) { row_ = std::move(row); }
  sqlite3_stmt* stmt() const { return s_; }

  bool is_null(int col) const { return sqlite3_column_type(s_, col) == SQLITE_NULL; }
  //! An INTEGER (not a REAL, a TEXT or a NULL).
  std::int64_t integer(int col) const;
  //! An INTEGER in [min, max].
  std::int64_t integer(int col, std::int64_t min, std::int64_t max) const;
  //! An INTEGER 0 or 1.
  bool flag(int col) const { return integer(col, 0, 1) != 0; }
  //! A finite REAL.
  double real(int col) const;
  //! A TEXT (possibly empty).
  std::string text(int col) const;
  //! A non-empty TEXT of at most `max_bytes` bytes (a category, a model name).
  std::string name_text(int col, std::size_t max_bytes) const;
  //! The BLOB of column `blob_col`: as many little-endian float32 values as the INTEGER column
  //! `dim_col` says, every one finite.
  std::vector<float> floats(int blob_col, int dim_col) const;
  //! The TEXT of `col` through `parse` (object_state_from_string, ...), whose InputError
  //! becomes a StoreCorrupt naming the column.
  template <typename Parse>
  auto parsed(int col, Parse parse) const {
    const std::string t = text(col);
    try {
      return parse(t);
    } catch (const InputError& e) {
      fail(col, e.what());
    }
  }

  //! The value of `col` as a row's name shows it: the number of an INTEGER, else its type and
  //! value ("TEXT 'x'").
  std::string id_text(int col) const {
    return sqlite3_column_type(s_, col) == SQLITE_INTEGER
               ? std::to_string(sqlite3_column_int64(s_, col))
               : describe(col);
  }

  //! Throws StoreCorrupt: "<where>: table T, <row>, column C: <rule>".
  [[noreturn]] void fail(int col, const std::string& rule) const;
  //! The same for a rule of the whole row (no column).
  [[noreturn]] void fail_row(const std::string& rule) const;

 private:
  //! The value of `col` as a message shows it: TEXT 'abc', REAL inf, INTEGER 3, NULL, BLOB of
  //! 12 bytes.
  std::string describe(int col) const;
  [[noreturn]] void wrong_type(int col, const char* wanted) const;

  sqlite3_stmt* s_;
  std::string where_, table_, row_;
};

}  // namespace store
}  // namespace pom
