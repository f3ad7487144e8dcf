#pragma once
// Every row of every table of a SQLite file (and the schema itself), read through a separate
// read-only connection, with exact encodings of reals and blobs: "the file holds exactly the
// same memory" means two dumps are equal.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace pom::test {

//! One line per schema object and per row, tables in name order, rows in rowid order.
inline std::vector<std::string> dump(const std::string& path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  std::vector<std::string> out;
  std::vector<std::string> tables;
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "SELECT name, sql FROM sqlite_master ORDER BY name", -1, &s, nullptr);
  while (sqlite3_step(s) == SQLITE_ROW) {
    const char* sql = reinterpret_cast<const char*>(sqlite3_column_text(s, 1));
    out.push_back(std::string("schema ") +
                  reinterpret_cast<const char*>(sqlite3_column_text(s, 0)) + ": " +
                  (sql ? sql : ""));
    if (sql && std::strncmp(sql, "CREATE TABLE", 12) == 0) {
      tables.push_back(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
    }
  }
  sqlite3_finalize(s);
  for (const std::string& t : tables) {
    sqlite3_prepare_v2(db, ("SELECT * FROM \"" + t + "\" ORDER BY rowid").c_str(), -1, &s, nullptr);
    while (sqlite3_step(s) == SQLITE_ROW) {
      std::string row = t + ":";
      for (int i = 0; i < sqlite3_column_count(s); ++i) {
        char buf[64];
        switch (sqlite3_column_type(s, i)) {
          case SQLITE_INTEGER:
            row += " i" + std::to_string(sqlite3_column_int64(s, i));
            break;
          case SQLITE_FLOAT: {
            const double d = sqlite3_column_double(s, i);
            std::uint64_t u;
            std::memcpy(&u, &d, 8);
            std::snprintf(buf, sizeof buf, " r%016llx", static_cast<unsigned long long>(u));
            row += buf;
            break;
          }
          case SQLITE_TEXT:
            row +=
                " t'" + std::string(reinterpret_cast<const char*>(sqlite3_column_text(s, i))) + "'";
            break;
          case SQLITE_BLOB: {
            const auto* b = static_cast<const unsigned char*>(sqlite3_column_blob(s, i));
            row += " b";
            for (int k = 0; k < sqlite3_column_bytes(s, i); ++k) {
              std::snprintf(buf, sizeof buf, "%02x", b[k]);
              row += buf;
            }
            break;
          }
          default:
            row += " NULL";
        }
      }
      out.push_back(row);
    }
    sqlite3_finalize(s);
  }
  sqlite3_close(db);
  return out;
}

}  // namespace pom::test
