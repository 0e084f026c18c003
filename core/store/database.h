#pragma once
// SQLite access for one project file. Every call is checked: a failure throws reef::Error carrying
// the SQL (when there is one) and SQLite's message. Prepared statements are created once per
// connection and cached by their SQL text. A Database is one connection: use it from one thread at a
// time (a job on a worker thread opens its own).

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace reef {

class Database;

// A prepared statement. Obtained from Database::prepare(); owned by the Database's cache, so keep
// only references and never use one after its Database is gone. Bind indices start at 1.
class Statement {
 public:
  Statement(Database& db, const std::string& sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Statement& bind(int index, double value);
  Statement& bind(int index, const std::string& value);
  Statement& bind(int index, const char* value) { return bind(index, std::string(value)); }
  Statement& bindBlob(int index, const void* data, std::size_t size);
  Statement& bindNull(int index);

  // Advances; true while a row is available. Throws on error (SQLITE_BUSY included, with a message
  // that says the file is locked).
  bool step();
  // step() that expects no row (INSERT/UPDATE/DELETE); resets afterwards.
  void run();
  // Resets the statement and clears its bindings, ready for reuse.
  void reset();

  std::int64_t int64(int col) const;
  double real(int col) const;
  std::string text(int col) const;
  std::vector<unsigned char> blob(int col) const;
  bool isNull(int col) const;

  const std::string& sql() const { return m_sql; }

 private:
  void check(int rc, const char* what) const;
  Database& m_db;
  sqlite3_stmt* m_stmt = nullptr;
  std::string m_sql;
};

enum class OpenMode {
  Create,     // a new file; fails if the path exists
  ReadWrite,  // an existing file, for edits; fails with a clear message if it is read-only
  ReadOnly,   // an existing file, for reading; works on read-only media
};

class Database {
 public:
  // Opens (or creates) `path` (":memory:" for an in-memory database with Create or ReadWrite).
  // Sets foreign_keys=ON, journal_mode=WAL (files only), synchronous=FULL, busy_timeout.
  // Does not check or migrate the schema: see core/store/schema.h.
  Database(const std::string& path, OpenMode mode, int busyTimeoutMs = 5000);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements without results.
  void exec(const std::string& sql);
  // A cached prepared statement, reset and ready for binding.
  Statement& prepare(const std::string& sql);
  // Convenience: first column of the first row as an integer (0 when there is no row or it is
  // NULL), with the arguments bound to ?1, ?2, ... in order.
  std::int64_t queryInt(const std::string& sql);
  template <typename... Args>
  std::int64_t queryInt(const std::string& sql, const Args&... args) {
    Statement& s = prepare(sql);
    int index = 0;
    (s.bind(++index, args), ...);
    std::int64_t v = s.step() && !s.isNull(0) ? s.int64(0) : 0;
    s.reset();
    return v;
  }

  std::int64_t lastInsertId() const;
  int changes() const;
  bool inTransaction() const;

  const std::string& path() const { return m_path; }
  OpenMode mode() const { return m_mode; }
  sqlite3* handle() const { return m_db; }

  // Throws reef::Error with context when rc is not OK/ROW/DONE.
  void check(int rc, const std::string& what) const;
  // Throws reef::Error when the file at path() is no longer the file this connection opened
  // (deleted, or replaced/moved while open): writing then would go to a file nobody will see again.
  void checkStillThere() const;

 private:
  sqlite3* m_db = nullptr;
  std::string m_path;
  OpenMode m_mode;
  unsigned long long m_device = 0, m_inode = 0;  // identity of the opened file (0: in memory)
  std::unordered_map<std::string, std::unique_ptr<Statement>> m_statements;
};

// RAII transaction: BEGIN IMMEDIATE on construction (takes the write lock at once, so a locked file
// fails before any work), ROLLBACK on destruction unless commit() was called. Never commits while
// an exception unwinds. Refuses to start when the project file was deleted or replaced while open
// (Database::checkStillThere), so no edit is reported done that would be lost at close.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& m_db;
  bool m_done = false;
};

// RAII read transaction: a deferred BEGIN so that many small reads take SQLite's shared lock once
// and see one consistent snapshot; ends (COMMIT) on destruction. Does nothing when a transaction
// is already open on the connection.
class ReadTransaction {
 public:
  explicit ReadTransaction(Database& db);
  ~ReadTransaction();
  ReadTransaction(const ReadTransaction&) = delete;
  ReadTransaction& operator=(const ReadTransaction&) = delete;

 private:
  Database& m_db;
  bool m_own = false;
};

}  // namespace reef
