#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <thread>

#include "core/store/database.h"
#include "core/store/schema.h"
#include "core/util/error.h"
#include "tests/common/temp_dir.h"
#include "tests/common/error_of.h"

using namespace reef;

namespace {

std::string tempDir() { return reef::scratchDir("reef_store"); }

}  // namespace

TEST(Database, PragmasAreSet) {
  std::string dir = tempDir();
  Database db(dir + "/p.reef", OpenMode::Create);
  EXPECT_EQ(db.queryInt("PRAGMA foreign_keys"), 1);
  EXPECT_EQ(db.queryInt("PRAGMA synchronous"), 2);  // FULL
  auto& s = db.prepare("PRAGMA journal_mode");
  ASSERT_TRUE(s.step());
  EXPECT_EQ(s.text(0), "wal");
}

TEST(Database, ErrorsCarrySqlAndMessage) {
  Database db(":memory:", OpenMode::Create);
  std::string msg = errorOf([&] { db.exec("SELECT * FROM no_such_table"); });
  EXPECT_NE(msg.find("no such table"), std::string::npos) << msg;
  EXPECT_NE(msg.find("SELECT * FROM no_such_table"), std::string::npos) << msg;
}

TEST(Database, PreparedStatementsAreCached) {
  Database db(":memory:", OpenMode::Create);
  db.exec("CREATE TABLE t(a INTEGER)");
  Statement* first = &db.prepare("INSERT INTO t VALUES (?)");
  first->bind(1, 7).run();
  Statement* second = &db.prepare("INSERT INTO t VALUES (?)");
  EXPECT_EQ(first, second);
  second->bind(1, 8).run();
  EXPECT_EQ(db.queryInt("SELECT sum(a) FROM t"), 15);
}

TEST(Transaction, RollsBackWhenAnExceptionUnwinds) {
  Database db(":memory:", OpenMode::Create);
  db.exec("CREATE TABLE t(a INTEGER)");
  try {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (1)");
    throw std::runtime_error("boom");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM t"), 0);
  EXPECT_FALSE(db.inTransaction());
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (1)");
    tx.commit();
  }
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM t"), 1);
}

TEST(Schema, CreatesEveryAggregateAndMarksTheFile) {
  Database db(":memory:", OpenMode::Create);
  initializeSchema(db);
  EXPECT_EQ(db.queryInt("PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(db.queryInt("PRAGMA application_id"), kApplicationId);
  for (const char* t : {"sources", "sequences", "patches", "models", "embeddings", "clusterings",
                        "clusters", "cluster_members", "classes", "exemplars", "journal", "jobs", "meta"}) {
    EXPECT_EQ(db.queryInt(std::string("SELECT count(*) FROM sqlite_master WHERE type='table' AND name='") +
                          t + "'"),
              1)
        << t;
  }
  EXPECT_EQ(checkSchema(db), kSchemaVersion);
}

TEST(Schema, MigratesAnOlderProjectKeepingItsData) {
  Database db(":memory:", OpenMode::Create);
  db.exec("PRAGMA application_id=" + std::to_string(kApplicationId));
  migrateTo(db, 1);
  EXPECT_EQ(db.queryInt("PRAGMA user_version"), 1);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM sqlite_master WHERE type='index' AND name='patches_by_sequence'"), 0);
  db.exec("INSERT INTO classes(name) VALUES ('coral')");
  EXPECT_EQ(checkSchema(db), 1);
  migrate(db);
  EXPECT_EQ(db.queryInt("PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM sqlite_master WHERE type='index' AND name='patches_by_sequence'"), 1);
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM classes WHERE name='coral'"), 1);
}

TEST(Schema, ForeignKeysCascade) {
  Database db(":memory:", OpenMode::Create);
  initializeSchema(db);
  db.exec("INSERT INTO sources(id, path, kind, width, height, fps, frame_count) VALUES (1, 'a', 'video', 640, 480, 10, 5)");
  db.exec("INSERT INTO sequences(id, source_id, kind, first_frame, last_frame, length) VALUES (1, 1, 'tracked', 0, 1, 2)");
  db.exec("INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) VALUES (1, 0, 0, 0, 0, 128, 128, 'png', x'00')");
  EXPECT_THROW(db.exec("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (99, 'tracked', 0, 1, 2)"), Error);
  db.exec("DELETE FROM sources WHERE id = 1");
  EXPECT_EQ(db.queryInt("SELECT count(*) FROM patches"), 0);
}

TEST(Schema, RefusesANewerFileWithoutChangingIt) {
  std::string dir = tempDir();
  std::string path = dir + "/new.reef";
  {
    Database db(path, OpenMode::Create);
    initializeSchema(db);
    db.exec("PRAGMA user_version=" + std::to_string(kSchemaVersion + 5));
  }
  Database db(path, OpenMode::ReadWrite);
  std::string msg = errorOf([&] { checkSchema(db); });
  EXPECT_NE(msg.find("newer ReefSearch"), std::string::npos) << msg;
  EXPECT_EQ(db.queryInt("PRAGMA user_version"), kSchemaVersion + 5);
}

TEST(Schema, RefusesAnotherProgramsDatabase) {
  Database db(":memory:", OpenMode::Create);
  db.exec("CREATE TABLE foreign_stuff(x)");
  std::string msg = errorOf([&] { checkSchema(db); });
  EXPECT_NE(msg.find("not a ReefSearch project"), std::string::npos) << msg;
}

TEST(Database, RefusesANonSqliteFile) {
  std::string dir = tempDir();
  std::string path = dir + "/junk.reef";
  { std::ofstream(path) << "this is not a database at all, just text that is long enough"; }
  std::string msg = errorOf([&] { Database db(path, OpenMode::ReadWrite); });
  EXPECT_NE(msg.find("not an SQLite database"), std::string::npos) << msg;
  std::ifstream in(path);
  std::string content((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(content.rfind("this is not", 0), 0u);
}

TEST(Database, RefusesAnEmptyFileWithoutWritingIt) {
  std::string dir = tempDir();
  std::string path = dir + "/empty.reef";
  { std::ofstream(path) << ""; }
  std::string msg = errorOf([&] { Database db(path, OpenMode::ReadWrite); });
  EXPECT_NE(msg.find("not an SQLite database"), std::string::npos) << msg;
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_size, 0);  // SQLite would have written a new database into it
}

// Opening and closing one more connection in this process must not drop the POSIX locks of the
// others (a header read with an ifstream did): a second process then believed it was alone,
// checkpointed and deleted the WAL under the open connection, and that connection's later edits
// went to the deleted file and were lost.
TEST(Database, AnotherConnectionOfTheProcessKeepsTheWalOfTheFirst) {
  if (std::system("command -v sqlite3 >/dev/null 2>&1") != 0) GTEST_SKIP() << "the sqlite3 shell is not installed";
  std::string dir = tempDir();
  std::string path = dir + "/wal.reef";
  {
    Database db(path, OpenMode::Create);
    initializeSchema(db);
  }
  Database writer(path, OpenMode::ReadWrite);
  writer.exec("INSERT INTO classes(name) VALUES ('first')");
  { Database other(path, OpenMode::ReadOnly); }  // e.g. the thumbnail loader's connection
  { Database other(path, OpenMode::ReadWrite, 100); }  // e.g. the workbench's checkpoint connection
  // Another process opens and closes the project (the CLI, a shell, a second window).
  ASSERT_EQ(std::system(("sqlite3 '" + path + "' 'SELECT count(*) FROM classes' >/dev/null").c_str()), 0);
  struct stat st {};
  EXPECT_EQ(::stat((path + "-wal").c_str(), &st), 0) << "the WAL of the open connection was deleted";
  writer.exec("INSERT INTO classes(name) VALUES ('second')");
  // Both edits are visible to a new process.
  const std::string out = dir + "/count.txt";
  ASSERT_EQ(std::system(("sqlite3 '" + path + "' 'SELECT count(*) FROM classes' > '" + out + "'").c_str()), 0);
  std::ifstream in(out);
  int n = 0;
  in >> n;
  EXPECT_EQ(n, 2);
}

TEST(Database, RefusesCreatingOverAnExistingFile) {
  std::string dir = tempDir();
  std::string path = dir + "/x.reef";
  { std::ofstream(path) << "x"; }
  std::string msg = errorOf([&] { Database db(path, OpenMode::Create); });
  EXPECT_NE(msg.find("already exists"), std::string::npos) << msg;
}

TEST(Database, ReadOnlyLocationGetsAClearMessageAndStillReads) {
  std::string dir = tempDir();
  std::string path = dir + "/ro.reef";
  {
    Database db(path, OpenMode::Create);
    initializeSchema(db);
    db.exec("INSERT INTO classes(name) VALUES ('sand')");
  }
  ASSERT_EQ(chmod(path.c_str(), 0444), 0);
  ASSERT_EQ(chmod(dir.c_str(), 0555), 0);
  {
    std::string msg = errorOf([&] { Database db(path, OpenMode::ReadWrite); });
    EXPECT_NE(msg.find("read-only"), std::string::npos) << msg;
  }
  {
    Database db(path, OpenMode::ReadOnly);
    EXPECT_EQ(db.queryInt("SELECT count(*) FROM classes"), 1);
    EXPECT_THROW(db.exec("INSERT INTO classes(name) VALUES ('coral')"), Error);
  }
  chmod(dir.c_str(), 0755);
}

TEST(Database, LockedFileGivesAClearMessage) {
  std::string dir = tempDir();
  std::string path = dir + "/locked.reef";
  {
    Database db(path, OpenMode::Create);
    initializeSchema(db);
  }
  Database holder(path, OpenMode::ReadWrite);
  Transaction hold(holder);
  holder.exec("INSERT INTO classes(name) VALUES ('a')");
  Database other(path, OpenMode::ReadWrite, /*busyTimeoutMs=*/50);
  std::string msg = errorOf([&] { Transaction tx(other); });
  EXPECT_NE(msg.find("locked by another process"), std::string::npos) << msg;
}
