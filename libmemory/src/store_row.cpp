#include "store_row.hpp"

#include <cmath>
#include <cstdio>

#include "store_codec.hpp"

namespace pom {
namespace store {

std::string Row::describe(int col) const {
  switch (sqlite3_column_type(s_, col)) {
    case SQLITE_INTEGER:
      return "INTEGER " + std::to_string(sqlite3_column_int64(s_, col));
    case SQLITE_FLOAT:
      return "REAL " + real_text(sqlite3_column_double(s_, col));
    case SQLITE_TEXT: {
      constexpr std::size_t kShown = 40;  // enough to recognise it, not a whole narration
      const std::string t = column_string(s_, col);
      return "TEXT '" + (t.size() > kShown ? t.substr(0, kShown) + "..." : t) + "'";
    }
    case SQLITE_BLOB:
      return "BLOB of " + std::to_string(sqlite3_column_bytes(s_, col)) + " bytes";
    default:
      return "NULL";
  }
}

void Row::fail(int col, const std::string& rule) const {
  const char* name = sqlite3_column_name(s_, col);
  throw StoreCorrupt(where_ + ": table " + table_ + (row_.empty() ? "" : ", " + row_) +
                     ", column " + (name ? name : std::to_string(col)) + ": " + rule);
}

void Row::fail_row(const std::string& rule) const {
  throw StoreCorrupt(where_ + ": table " + table_ + (row_.empty() ? "" : ", " + row_) + ": " +
                     rule);
}

void Row::wrong_type(int col, const char* wanted) const {
  fail(col, describe(col) + " where " + wanted + " belongs");
}

std::int64_t Row::integer(int col) const {
  if (sqlite3_column_type(s_, col) != SQLITE_INTEGER) wrong_type(col, "an INTEGER");
  return sqlite3_column_int64(s_, col);
}

std::int64_t Row::integer(int col, std::int64_t min, std::int64_t max) const {
  const std::int64_t v = integer(col);
  if (v < min || v > max) {
    fail(col, std::to_string(v) + " is outside [" + std::to_string(min) + ", " +
                  std::to_string(max) + "]");
  }
  return v;
}

double Row::real(int col) const {
  if (sqlite3_column_type(s_, col) != SQLITE_FLOAT) wrong_type(col, "a REAL");
  const double v = sqlite3_column_double(s_, col);
  if (!std::isfinite(v)) fail(col, describe(col) + " is not finite");
  return v;
}

std::string Row::text(int col) const {
  if (sqlite3_column_type(s_, col) != SQLITE_TEXT) wrong_type(col, "a TEXT");
  return column_string(s_, col);
}

std::string Row::name_text(int col, std::size_t max_bytes) const {
  std::string t = text(col);
  if (t.empty()) fail(col, "is empty");
  if (t.size() > max_bytes) {
    fail(col,
         "has " + std::to_string(t.size()) + " bytes (at most " + std::to_string(max_bytes) + ")");
  }
  return t;
}

std::vector<float> Row::floats(int blob_col, int dim_col) const {
  const std::int64_t dim = integer(dim_col, 0, std::int64_t(1) << 28);
  if (sqlite3_column_type(s_, blob_col) != SQLITE_BLOB) wrong_type(blob_col, "a BLOB");
  const int bytes = sqlite3_column_bytes(s_, blob_col);
  if (std::int64_t(bytes) != 4 * dim) {
    fail(blob_col, "BLOB of " + std::to_string(bytes) + " bytes does not hold " +
                       std::to_string(dim) + " float32 values (" + std::to_string(4 * dim) +
                       " bytes)");
  }
  std::vector<float> v = decode_floats(sqlite3_column_blob(s_, blob_col), bytes, dim, where_);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) fail(blob_col, "value " + std::to_string(i) + " is not finite");
  }
  return v;
}

}  // namespace store
}  // namespace pom
