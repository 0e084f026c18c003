#include "core/store/database.h"

#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "core/util/error.h"
#include "core/util/fileio.h"

namespace reef {

namespace {

std::string folderOf(const std::string& path) {
  auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// Writable for us, and not marked read-only by its permission bits (root ignores the bits, but a
// file or folder that a person marked read-only must not be written to by us either).
bool writable(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return false;
  return ::access(path.c_str(), W_OK) == 0 && (st.st_mode & 0222) != 0;
}

bool isBusy(int rc) { return (rc & 0xff) == SQLITE_BUSY || (rc & 0xff) == SQLITE_LOCKED; }

}  // namespace

// ---------------------------------------------------------------------------------------------
Statement::Statement(Database& db, const std::string& sql) : m_db(db), m_sql(sql) {
  int rc = sqlite3_prepare_v2(db.handle(), sql.c_str(), static_cast<int>(sql.size()), &m_stmt, nullptr);
  db.check(rc, "prepare: " + sql);
}

Statement::~Statement() { sqlite3_finalize(m_stmt); }

void Statement::check(int rc, const char* what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  m_db.check(rc, std::string(what) + ": " + m_sql);
}

Statement& Statement::bind(int index, std::int64_t value) {
  check(sqlite3_bind_int64(m_stmt, index, value), "bind");
  return *this;
}
Statement& Statement::bind(int index, double value) {
  check(sqlite3_bind_double(m_stmt, index, value), "bind");
  return *this;
}
Statement& Statement::bind(int index, const std::string& value) {
  check(sqlite3_bind_text(m_stmt, index, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT),
        "bind");
  return *this;
}
Statement& Statement::bindBlob(int index, const void* data, std::size_t size) {
  check(sqlite3_bind_blob64(m_stmt, index, size ? data : "", size, SQLITE_TRANSIENT), "bind");
  return *this;
}
Statement& Statement::bindNull(int index) {
  check(sqlite3_bind_null(m_stmt, index), "bind");
  return *this;
}

bool Statement::step() {
  int rc = sqlite3_step(m_stmt);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sqlite3_reset(m_stmt);
  check(rc, "step");
  return false;
}

void Statement::run() {
  step();
  reset();
}

void Statement::reset() {
  sqlite3_reset(m_stmt);
  sqlite3_clear_bindings(m_stmt);
}

std::int64_t Statement::int64(int col) const { return sqlite3_column_int64(m_stmt, col); }
double Statement::real(int col) const { return sqlite3_column_double(m_stmt, col); }
std::string Statement::text(int col) const {
  auto* p = sqlite3_column_text(m_stmt, col);
  int n = sqlite3_column_bytes(m_stmt, col);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<size_t>(n)) : std::string();
}
std::vector<unsigned char> Statement::blob(int col) const {
  auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(m_stmt, col));
  int n = sqlite3_column_bytes(m_stmt, col);
  return p ? std::vector<unsigned char>(p, p + n) : std::vector<unsigned char>();
}
bool Statement::isNull(int col) const { return sqlite3_column_type(m_stmt, col) == SQLITE_NULL; }

// ---------------------------------------------------------------------------------------------
Database::Database(const std::string& path, OpenMode mode, int busyTimeoutMs) : m_path(path), m_mode(mode) {
  const bool memory = path == ":memory:";
  int flags = SQLITE_OPEN_NOMUTEX;
  std::string target = path;
  if (!memory) {
    bool exists = pathExists(path);
    if (mode == OpenMode::Create) {
      REEF_CHECK(!exists, path, ": already exists (choose another name or open it)");
      REEF_CHECK(writable(folderOf(path)), path, ": cannot create a project here (",
                 folderOf(path), " is not writable)");
    } else {
      REEF_CHECK(exists, path, ": no such project file");
      // The file is never opened here outside SQLite: closing any descriptor of a file drops every
      // POSIX lock this process holds on it, so a header read with an ifstream while another
      // connection of the process was open let a second process think it was alone, checkpoint
      // and delete the WAL under that connection, whose later edits were lost (seen with the
      // workbench's thumbnail and checkpoint connections and an sqlite3 shell). The size comes from
      // stat(); an empty file (which SQLite would take for an empty database and write into) is
      // refused here, any other non-SQLite file by SQLite's own header check below.
      struct stat fileStat {};
      REEF_CHECK(::stat(path.c_str(), &fileStat) == 0 && S_ISREG(fileStat.st_mode) && fileStat.st_size > 0, path,
                 ": not a ReefSearch project (not an SQLite database)");
      if (mode == OpenMode::ReadWrite) {
        REEF_CHECK(writable(path), path,
                   ": the project file is read-only (copy it somewhere writable to edit it)");
        REEF_CHECK(writable(folderOf(path)), path, ": its folder ", folderOf(path),
                   " is read-only, so SQLite cannot keep its journal there (copy the project somewhere "
                   "writable to edit it)");
      }
    }
  }
  if (mode == OpenMode::ReadOnly && !memory) {
    flags |= SQLITE_OPEN_READONLY | SQLITE_OPEN_URI;
    // On read-only media the WAL index cannot be created: read the file as immutable then.
    bool folderWritable = writable(folderOf(path));
    target = "file:" + path + (folderWritable ? "?mode=ro" : "?immutable=1");
  } else {
    flags |= SQLITE_OPEN_READWRITE;
    if (mode == OpenMode::Create || memory) flags |= SQLITE_OPEN_CREATE;
  }
  int rc = sqlite3_open_v2(target.c_str(), &m_db, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = m_db ? sqlite3_errmsg(m_db) : "out of memory";
    sqlite3_close(m_db);
    m_db = nullptr;
    REEF_FAIL(path, ": cannot open (", msg, ")");
  }
  sqlite3_extended_result_codes(m_db, 1);
  if (!memory) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
      m_device = static_cast<unsigned long long>(st.st_dev);
      m_inode = static_cast<unsigned long long>(st.st_ino);
    }
  }
  sqlite3_busy_timeout(m_db, busyTimeoutMs);
  if (!memory && mode != OpenMode::Create) {
    // SQLite reads the header on the first statement: a file that is not a database is refused
    // before anything is written to it.
    const int probe = sqlite3_exec(m_db, "PRAGMA schema_version", nullptr, nullptr, nullptr);
    if ((probe & 0xff) == SQLITE_NOTADB) {
      sqlite3_close_v2(m_db);
      m_db = nullptr;
      REEF_FAIL(path, ": not a ReefSearch project (not an SQLite database)");
    }
  }
  try {
    // Reading the schema here turns "file is not a database" into a clear message early.
    exec("PRAGMA foreign_keys=ON");
    queryInt("PRAGMA user_version");
    if (mode != OpenMode::ReadOnly && !memory) {
      exec("PRAGMA journal_mode=WAL");
    }
    // FULL: a merge that returned is on disk even after a power cut.
    exec("PRAGMA synchronous=FULL");
    // Survey-sized projects (100k sequences, ~1 GB with patch images): a 32 MiB page cache and
    // memory-mapped reads keep the workbench's small queries off the read() system call.
    exec("PRAGMA cache_size=-32768");
    if (!memory) exec("PRAGMA mmap_size=268435456");
    exec("PRAGMA temp_store=MEMORY");
  } catch (...) {
    // Finalize the statements cached so far first: sqlite3_close() refuses (SQLITE_BUSY) a
    // connection with live statements, which leaked the connection of every file that failed here.
    m_statements.clear();
    sqlite3_close_v2(m_db);
    m_db = nullptr;
    throw;
  }
}

Database::~Database() {
  m_statements.clear();
  // _v2: never leaks the connection, even if a statement outside the cache is still alive.
  if (m_db) sqlite3_close_v2(m_db);
}

void Database::check(int rc, const std::string& what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  std::string msg = m_db ? sqlite3_errmsg(m_db) : sqlite3_errstr(rc);
  if (isBusy(rc)) REEF_FAIL(m_path, ": the project is locked by another process (", msg, "); try again when it is done");
  int primary = rc & 0xff;
  if (primary == SQLITE_NOTADB) REEF_FAIL(m_path, ": not a ReefSearch project (", msg, ")");
  if (primary == SQLITE_CORRUPT) REEF_FAIL(m_path, ": the project file is damaged (", msg, ")");
  if (primary == SQLITE_READONLY) REEF_FAIL(m_path, ": the project is read-only (", msg, ")");
  if (primary == SQLITE_FULL) REEF_FAIL(m_path, ": the disk is full; nothing of this change was written (", msg, ")");
  if (primary == SQLITE_IOERR) REEF_FAIL(m_path, ": disk I/O error (", msg, "); nothing of this change was written");
  REEF_FAIL(m_path, ": ", msg, " [", what, "]");
}

void Database::checkStillThere() const {
  if (m_inode == 0) return;
  struct stat st {};
  bool same = ::stat(m_path.c_str(), &st) == 0 && static_cast<unsigned long long>(st.st_dev) == m_device &&
              static_cast<unsigned long long>(st.st_ino) == m_inode;
  REEF_CHECK(same, m_path, ": the project file was moved or deleted while open; nothing of this change was "
             "written (reopen the project where it is now)");
}

void Database::exec(const std::string& sql) {
  char* err = nullptr;
  int rc = sqlite3_exec(m_db, sql.c_str(), nullptr, nullptr, &err);
  if (err) sqlite3_free(err);
  check(rc, sql);
}

Statement& Database::prepare(const std::string& sql) {
  auto it = m_statements.find(sql);
  if (it == m_statements.end()) {
    it = m_statements.emplace(sql, std::make_unique<Statement>(*this, sql)).first;
  } else {
    it->second->reset();
  }
  return *it->second;
}

std::int64_t Database::queryInt(const std::string& sql) {
  Statement& s = prepare(sql);
  std::int64_t v = s.step() ? s.int64(0) : 0;
  s.reset();
  return v;
}

std::int64_t Database::lastInsertId() const { return sqlite3_last_insert_rowid(m_db); }
int Database::changes() const { return sqlite3_changes(m_db); }
bool Database::inTransaction() const { return sqlite3_get_autocommit(m_db) == 0; }

// ---------------------------------------------------------------------------------------------
Transaction::Transaction(Database& db) : m_db(db) {
  m_db.checkStillThere();
  m_db.exec("BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  if (!m_done) {
    // Never throw from a destructor; a failed rollback leaves SQLite to roll back on close.
    sqlite3_exec(m_db.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
  }
}

void Transaction::commit() {
  m_db.exec("COMMIT");
  m_done = true;
}

ReadTransaction::ReadTransaction(Database& db) : m_db(db) {
  if (!db.inTransaction()) {
    db.exec("BEGIN");
    m_own = true;
  }
}

ReadTransaction::~ReadTransaction() {
  if (m_own) sqlite3_exec(m_db.handle(), "COMMIT", nullptr, nullptr, nullptr);
}

}  // namespace reef
