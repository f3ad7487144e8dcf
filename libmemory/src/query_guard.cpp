#include "query_guard.hpp"

#include <strings.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <utility>

#include "pom/memory/errors.hpp"
#include "statement_cache.hpp"
#include "store_codec.hpp"

namespace pom {
namespace store {
namespace {

struct QueryGuard {
  std::string denied;         // first action the authorizer refused, for the message
  bool schema_write = false;  // the statement would write sqlite_master
  std::chrono::steady_clock::time_point deadline;
  bool timed_out = false;
};

const char* action_name(int action) {
  switch (action) {
    case SQLITE_CREATE_INDEX:
    case SQLITE_CREATE_TEMP_INDEX:
      return "CREATE INDEX";
    case SQLITE_CREATE_TABLE:
    case SQLITE_CREATE_TEMP_TABLE:
      return "CREATE TABLE";
    case SQLITE_CREATE_TRIGGER:
    case SQLITE_CREATE_TEMP_TRIGGER:
      return "CREATE TRIGGER";
    case SQLITE_CREATE_VIEW:
    case SQLITE_CREATE_TEMP_VIEW:
      return "CREATE VIEW";
    case SQLITE_CREATE_VTABLE:
      return "CREATE VIRTUAL TABLE";
    case SQLITE_DELETE:
      return "DELETE";
    case SQLITE_DROP_INDEX:
    case SQLITE_DROP_TEMP_INDEX:
      return "DROP INDEX";
    case SQLITE_DROP_TABLE:
    case SQLITE_DROP_TEMP_TABLE:
      return "DROP TABLE";
    case SQLITE_DROP_TRIGGER:
    case SQLITE_DROP_TEMP_TRIGGER:
      return "DROP TRIGGER";
    case SQLITE_DROP_VIEW:
    case SQLITE_DROP_TEMP_VIEW:
      return "DROP VIEW";
    case SQLITE_DROP_VTABLE:
      return "DROP VIRTUAL TABLE";
    case SQLITE_INSERT:
      return "INSERT";
    case SQLITE_UPDATE:
      return "UPDATE";
    case SQLITE_PRAGMA:
      return "PRAGMA";
    case SQLITE_TRANSACTION:
      return "a transaction statement";
    case SQLITE_SAVEPOINT:
      return "SAVEPOINT";
    case SQLITE_ATTACH:
      return "ATTACH";
    case SQLITE_DETACH:
      return "DETACH";
    case SQLITE_ALTER_TABLE:
      return "ALTER TABLE";
    case SQLITE_REINDEX:
      return "REINDEX";
    case SQLITE_ANALYZE:
      return "ANALYZE";
    case SQLITE_FUNCTION:
      return "this function";
    default:
      return "this statement";
  }
}

// Pragmas that only describe the schema, whatever their argument.
bool introspection_pragma(const char* name) {
  static const char* const kAllowed[] = {"table_info",      "table_xinfo", "table_list",
                                         "index_list",      "index_info",  "index_xinfo",
                                         "foreign_key_list"};
  if (name == nullptr) return false;
  for (const char* a : kAllowed) {
    if (strcasecmp(name, a) == 0) return true;
  }
  return false;
}

// Defence in depth behind sqlite3_stmt_readonly, which lets ATTACH, DETACH, BEGIN/COMMIT and
// some PRAGMA writes (e.g. foreign_keys=OFF) through as "read-only".
int query_authorizer(void* user, int action, const char* a1, const char* a2, const char*,
                     const char*) {
  auto* guard = static_cast<QueryGuard*>(user);
  bool allow = false;
  switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_RECURSIVE:
      allow = true;
      break;
    case SQLITE_FUNCTION:
      allow = a2 == nullptr || strcasecmp(a2, "load_extension") != 0;
      break;
    case SQLITE_PRAGMA:
      allow = introspection_pragma(a1);
      break;
    default:
      allow = false;
  }
  if (allow) return SQLITE_OK;
  // DDL first asks to write sqlite_master and only then names itself (DROP TABLE x): let the
  // parse go on to the statement's own action so the message can name it. Nothing runs during
  // preparation, and query() refuses any statement that met a refusal, so this is still a no.
  const bool schema_write =
      (action == SQLITE_INSERT || action == SQLITE_UPDATE || action == SQLITE_DELETE) && a1 &&
      (strcasecmp(a1, "sqlite_master") == 0 || strcasecmp(a1, "sqlite_temp_master") == 0 ||
       strcasecmp(a1, "sqlite_schema") == 0 || strcasecmp(a1, "sqlite_temp_schema") == 0);
  if (schema_write) {
    guard->schema_write = true;
    return SQLITE_OK;
  }
  if (guard->denied.empty()) {
    guard->denied = action_name(action);
    if (action == SQLITE_PRAGMA && a1) guard->denied += std::string(" ") + a1;
    if (action == SQLITE_FUNCTION && a2) guard->denied += std::string(" ") + a2 + "()";
    if (a1 && action != SQLITE_PRAGMA && action != SQLITE_FUNCTION &&
        action != SQLITE_TRANSACTION && action != SQLITE_SAVEPOINT) {
      guard->denied += std::string(" ") + a1;
    }
  }
  return SQLITE_DENY;
}

int query_progress(void* user) {
  auto* guard = static_cast<QueryGuard*>(user);
  if (std::chrono::steady_clock::now() > guard->deadline) {
    guard->timed_out = true;
    return 1;
  }
  return 0;
}

// True when only whitespace, semicolons and comments follow the first statement.
bool only_trivia(const char* p, const char* end) {
  while (p < end) {
    if (std::isspace(static_cast<unsigned char>(*p)) || *p == ';') {
      ++p;
    } else if (end - p >= 2 && p[0] == '-' && p[1] == '-') {
      while (p < end && *p != '\n') ++p;
    } else if (end - p >= 2 && p[0] == '/' && p[1] == '*') {
      const char* q = p + 2;
      while (q + 1 < end && !(q[0] == '*' && q[1] == '/')) ++q;
      if (q + 1 >= end) return true;  // an unterminated comment runs to the end
      p = q + 2;
    } else {
      return false;
    }
  }
  return true;
}

}  // namespace

std::vector<std::vector<std::string>> run_read_only_query(sqlite3* db, const std::string& sql,
                                                          std::size_t max_rows,
                                                          double max_seconds) {
  QueryGuard guard;
  guard.deadline = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(max_seconds));
  // Installed for preparation (where the authorizer runs) and stepping (the time limit).
  struct Hooks {
    sqlite3* db;
    Hooks(sqlite3* d, QueryGuard* g) : db(d) {
      sqlite3_set_authorizer(db, query_authorizer, g);
      sqlite3_progress_handler(db, 1000, query_progress, g);
    }
    ~Hooks() {
      sqlite3_set_authorizer(db, nullptr, nullptr);
      sqlite3_progress_handler(db, 0, nullptr, nullptr);
    }
  };
  Stmt stmt;
  {
    Hooks hooks(db, &guard);
    sqlite3_stmt* raw = nullptr;
    const char* tail = nullptr;
    const int rc = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &raw, &tail);
    stmt.reset(raw);
    if (!guard.denied.empty()) {
      throw InputError("query refused: " + guard.denied +
                       " is not allowed, the database is read-only for queries");
    }
    if (guard.schema_write) {
      throw InputError(
          "query refused: changing the schema is not allowed, the database is "
          "read-only for queries");
    }
    if (rc != SQLITE_OK) throw InputError(std::string("query refused: ") + sqlite3_errmsg(db));
    if (!stmt) throw InputError("query refused: the SQL holds no statement");
    if (tail != nullptr && !only_trivia(tail, sql.c_str() + sql.size())) {
      throw InputError("query refused: only one statement is allowed, but more SQL follows '" +
                       std::string(sql.c_str(), tail) + "'");
    }
    if (!sqlite3_stmt_readonly(stmt.get())) {
      throw InputError(
          "query refused: the statement would change the database; queries are "
          "read-only");
    }

    std::vector<std::vector<std::string>> rows;
    const int n = sqlite3_column_count(stmt.get());
    rows.emplace_back();
    for (int i = 0; i < n; ++i) {
      const char* name = sqlite3_column_name(stmt.get(), i);
      rows.back().push_back(name ? name : "");
    }
    for (;;) {
      const int step = sqlite3_step(stmt.get());
      if (step == SQLITE_DONE) break;
      if (step != SQLITE_ROW) {
        if (guard.timed_out) {
          char limit[32];
          std::snprintf(limit, sizeof limit, "%g", max_seconds);
          throw InputError(std::string("query stopped: it ran longer than the time limit of ") +
                           limit + " s");
        }
        throw InputError(std::string("query failed: ") + sqlite3_errmsg(db));
      }
      if (rows.size() > max_rows) {  // header + max_rows rows already
        std::vector<std::string> note(static_cast<std::size_t>(std::max(n, 1)));
        note[0] = "(truncated: more than " + std::to_string(max_rows) + " rows)";
        rows.push_back(std::move(note));
        break;
      }
      std::vector<std::string> row;
      row.reserve(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) {
        switch (sqlite3_column_type(stmt.get(), i)) {
          case SQLITE_NULL:
            row.emplace_back("NULL");
            break;
          case SQLITE_FLOAT:
            row.push_back(real_text(sqlite3_column_double(stmt.get(), i)));
            break;
          case SQLITE_BLOB:
            row.push_back("<blob of " + std::to_string(sqlite3_column_bytes(stmt.get(), i)) +
                          " bytes>");
            break;
          default:
            row.push_back(column_string(stmt.get(), i));
        }
      }
      rows.push_back(std::move(row));
    }
    stmt.reset();  // ends the read transaction before the hooks go
    return rows;
  }
}

}  // namespace store
}  // namespace pom
