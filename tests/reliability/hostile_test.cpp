// Hostile environments for a project file: the disk fills up, the file is deleted while open,
// the file or the whole mount is read-only, two writers share the file. In each case the person's
// edits that returned are kept, a failed edit leaves nothing half-written, and the message says
// what happened. The tmpfs cases need root (mount); they skip elsewhere.

#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "tests/common/curation_fixture.h"
#include "core/project/curation.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"
#include "tests/common/temp_dir.h"

using namespace reef;

namespace {

std::string tempDir() { return reef::scratchDir("reef_hostile"); }

// A tmpfs of `size` mounted on a fresh temp dir; unmounted (lazily, so that a test that failed
// with a file still open cannot leave it behind) and removed on destruction.
class TmpfsMount {
 public:
  explicit TmpfsMount(const std::string& size) : m_dir(tempDir()) {
    std::string opts = "size=" + size;
    m_mounted = ::mount("tmpfs", m_dir.c_str(), "tmpfs", 0, opts.c_str()) == 0;
  }
  ~TmpfsMount() {
    if (m_mounted) ::umount2(m_dir.c_str(), MNT_DETACH);
    ::rmdir(m_dir.c_str());
  }
  TmpfsMount(const TmpfsMount&) = delete;
  TmpfsMount& operator=(const TmpfsMount&) = delete;
  bool mounted() const { return m_mounted; }
  const std::string& dir() const { return m_dir; }
  bool remountReadOnly() {
    return ::mount("tmpfs", m_dir.c_str(), "tmpfs", MS_REMOUNT | MS_RDONLY, nullptr) == 0;
  }

 private:
  std::string m_dir;
  bool m_mounted = false;
};

std::unique_ptr<Project> makeProject(const std::string& path, int n, int k) {
  return reef::testing::makeRoundRobinProject(path, n, k);
}

std::string snapshot(Project& p) {
  return reef::testing::tableSnapshot(p, {"SELECT id, name, coalesce(class_id, 0), reviewed, junk, label FROM clusters ORDER BY id",
                                          "SELECT sequence_id, cluster_id, 0, 0, 0, 0 FROM cluster_members ORDER BY sequence_id",
                                          "SELECT id, name, color, 0, 0, 0 FROM classes ORDER BY id",
                                          "SELECT id, kind, undone, 0, 0, 0 FROM journal ORDER BY id",
                                          "SELECT id, sequence_id, ord, length(image), 0, 0 FROM patches ORDER BY id"});
}

std::string integrity(Project& p) {
  auto& q = p.db().prepare("PRAGMA integrity_check");
  std::string r = q.step() ? q.text(0) : "";
  q.reset();
  return r;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

void writeFile(const std::string& path, std::size_t bytes) {
  std::ofstream out(path, std::ios::binary);
  std::vector<char> block(4096);
  std::mt19937 rng(1);
  for (auto& b : block) b = static_cast<char>(rng());
  for (std::size_t done = 0; done < bytes; done += block.size()) out.write(block.data(), static_cast<std::streamsize>(block.size()));
}

}  // namespace

// (a) The disk fills up during a long session of edits and inserts: the failing change is refused
// with "the disk is full" and leaves nothing behind; after space is freed, the project is intact
// and holds every edit that returned.
TEST(Hostile, DiskFullRefusesTheChangeAndKeepsEverythingElse) {
  TmpfsMount fs("1m");
  if (!fs.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root)";
  const std::string filler = fs.dir() + "/filler.bin";
  writeFile(filler, 128 * 1024);  // freed later to make room again
  const std::string path = fs.dir() + "/p.reef";
  std::vector<std::int64_t> returned;  // journal ids of the edits that returned
  std::string lastGood;
  std::int64_t patchesStored = 0;
  {
    auto p = makeProject(path, 40, 8);
    Curation c(*p);
    std::mt19937 rng(3);
    std::vector<unsigned char> blob(6000);
    bool full = false;
    lastGood = snapshot(*p);
    for (int i = 0; i < 100000 && !full; ++i) {
      try {
        auto cl = c.clusters();
        if (i % 3 == 0) {
          // A patch-sized insert: what `reefsearch track` writes.
          for (auto& b : blob) b = static_cast<unsigned char>(rng());
          Transaction tx(p->db());
          auto& s = p->db().prepare(
              "INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) "
              "VALUES (1, ?, 0, 0, 0, 128, 128, 'png', ?)");
          s.bind(1, i).bindBlob(2, blob.data(), blob.size()).run();
          tx.commit();
          ++patchesStored;
        } else if (i % 3 == 1) {
          EditResult r = c.setReviewed({cl[static_cast<size_t>(i) % cl.size()].id}, (i / 3) % 2 == 0);
          if (r.journalId) returned.push_back(r.journalId);
        } else {
          if (c.classes().size() < 3) {
            returned.push_back(c.createClass("class" + std::to_string(i), "#336699").journalId);
          } else {
            EditResult r = c.renameCluster(cl[static_cast<size_t>(i) % cl.size()].id, "name " + std::to_string(i));
            if (r.journalId) returned.push_back(r.journalId);
          }
        }
        lastGood = snapshot(*p);
      } catch (const Error& e) {
        full = true;
        std::printf("disk full after %d steps (%zu edits, %lld patches returned): %s\n", i, returned.size(),
                    static_cast<long long>(patchesStored), e.what());
        EXPECT_TRUE(contains(e.what(), "disk is full")) << e.what();
        EXPECT_TRUE(contains(e.what(), "nothing of this change was written")) << e.what();
        // Nothing of the failed change is visible on this connection either.
        EXPECT_EQ(snapshot(*p), lastGood);
      }
    }
    ASSERT_TRUE(full) << "the 1 MiB disk never filled up";
    EXPECT_GT(returned.size(), 10u);
    // Free space: the session goes on on the same connection.
    ASSERT_EQ(::unlink(filler.c_str()), 0);
    EXPECT_EQ(integrity(*p), "ok");
    EditResult more = c.setReviewed({c.clusters()[0].id}, !c.clusters()[0].reviewed);
    ASSERT_NE(more.journalId, 0);
    returned.push_back(more.journalId);
    lastGood = snapshot(*p);
  }
  auto p = Project::open(path);
  EXPECT_EQ(integrity(*p), "ok");
  EXPECT_EQ(p->db().queryInt("PRAGMA foreign_key_check"), 0);
  EXPECT_EQ(snapshot(*p), lastGood);
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM patches"), patchesStored);
  for (auto id : returned) {
    EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM journal WHERE id = " + std::to_string(id)), 1) << id;
  }
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM journal"), static_cast<std::int64_t>(returned.size()));
}

// (b) The project file is deleted while it is open: the next edit is refused with a clear message
// (an edit reported done on an unlinked file would be lost at close); the path then says there is
// no such project.
TEST(Hostile, ProjectFileDeletedWhileOpen) {
  const std::string path = tempDir() + "/p.reef";
  auto p = makeProject(path, 20, 4);
  Curation c(*p);
  auto cl = c.clusters();
  c.merge({cl[0].id, cl[1].id});
  ASSERT_EQ(::unlink(path.c_str()), 0);
  try {
    c.setReviewed({cl[0].id}, true);
    ADD_FAILURE() << "an edit of a deleted project was reported done";
  } catch (const Error& e) {
    std::string m = e.what();
    std::printf("edit after unlink: %s\n", m.c_str());
    EXPECT_TRUE(contains(m, "moved or deleted")) << m;
    EXPECT_TRUE(contains(m, "nothing of this change was written")) << m;
  }
  // Reads still work on the open handle.
  EXPECT_EQ(c.clusters().size(), 3u);
  try {
    Project::open(path);
    ADD_FAILURE() << "opened a deleted project";
  } catch (const Error& e) {
    EXPECT_TRUE(contains(e.what(), "no such project file")) << e.what();
  }
  try {
    Project::open(path, OpenMode::ReadOnly);
    ADD_FAILURE() << "opened a deleted project";
  } catch (const Error& e) {
    EXPECT_TRUE(contains(e.what(), "no such project file")) << e.what();
  }
}

// (c) A read-only file (chmod 0444) and a read-only mount: opening for writing is refused with a
// clear message; opening for reading works.
TEST(Hostile, ReadOnlyFileRefusesWritingAndAllowsReading) {
  const std::string path = tempDir() + "/p.reef";
  std::string before;
  {
    auto p = makeProject(path, 20, 4);
    before = snapshot(*p);
  }
  ASSERT_EQ(::chmod(path.c_str(), 0444), 0);
  try {
    Project::open(path, OpenMode::ReadWrite);
    ADD_FAILURE() << "opened a 0444 project for writing";
  } catch (const Error& e) {
    std::printf("0444 file: %s\n", e.what());
    EXPECT_TRUE(contains(e.what(), "read-only")) << e.what();
  }
  auto p = Project::open(path, OpenMode::ReadOnly);
  EXPECT_EQ(snapshot(*p), before);
  EXPECT_EQ(Curation(*p).clusters().size(), 4u);
}

TEST(Hostile, ReadOnlyMountRefusesWritingAndAllowsReading) {
  TmpfsMount fs("1m");
  if (!fs.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root)";
  const std::string path = fs.dir() + "/p.reef";
  std::string before;
  {
    auto p = makeProject(path, 20, 4);
    Curation(*p).merge({1, 2});
    before = snapshot(*p);
  }
  if (!fs.remountReadOnly()) GTEST_SKIP() << "cannot remount the tmpfs read-only";
  try {
    Project::open(path, OpenMode::ReadWrite);
    ADD_FAILURE() << "opened a project on a read-only mount for writing";
  } catch (const Error& e) {
    std::printf("read-only mount: %s\n", e.what());
    EXPECT_TRUE(contains(e.what(), "read-only")) << e.what();
  }
  auto p = Project::open(path, OpenMode::ReadOnly);
  EXPECT_EQ(snapshot(*p), before);
  EXPECT_EQ(integrity(*p), "ok");
  EXPECT_EQ(Curation(*p).history().size(), 1u);
}

// (d) Two writers on one file: alternate edits both succeed and the journal holds them in order;
// a writer holding a long transaction makes the other fail with "locked by another process" after
// the busy timeout, with nothing half-written.
TEST(Hostile, TwoWritersAlternateAndALongTransactionLocksTheOtherOut) {
  const std::string path = tempDir() + "/p.reef";
  makeProject(path, 30, 10);
  auto p1 = Project::open(path);
  auto p2 = Project::open(path);
  Curation c1(*p1), c2(*p2);
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 20; ++i) {
    Curation& c = i % 2 ? c2 : c1;
    auto cl = c.clusters();
    EditResult r = i % 4 == 3 ? c.merge({cl[0].id, cl[1].id}) : c.setReviewed({cl[static_cast<size_t>(i) % cl.size()].id}, true);
    if (i % 4 != 3 && r.journalId == 0) {
      r = c.renameCluster(cl[0].id, "n" + std::to_string(i));
    }
    ASSERT_NE(r.journalId, 0) << i;
    ids.push_back(r.journalId);
  }
  for (size_t i = 1; i < ids.size(); ++i) EXPECT_GT(ids[i], ids[i - 1]);
  auto h = c1.history();
  ASSERT_EQ(h.size(), ids.size());
  for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(h[i].id, ids[i]);
  // Undo by one writer sees the other's last edit.
  EXPECT_EQ(c1.undo().journalId, ids.back());

  const std::string before = snapshot(*p2);
  {
    Transaction longTx(p1->db());
    p1->db().exec("UPDATE clusters SET name = 'held' WHERE id = " + std::to_string(c1.clusters()[0].id));
    auto t0 = std::chrono::steady_clock::now();
    try {
      c2.setReviewed({c2.clusters()[0].id}, false);
      ADD_FAILURE() << "an edit went through while another writer held the project";
    } catch (const Error& e) {
      EXPECT_TRUE(contains(e.what(), "locked by another process")) << e.what();
      std::printf("second writer: %s\n", e.what());
    }
    double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GE(waited, 4.0);  // the 5 s busy timeout, not an immediate failure
    // longTx rolls back here.
  }
  EXPECT_EQ(snapshot(*p2), before);
  EXPECT_EQ(snapshot(*p1), before);
  // The lock is gone: the refused writer can go on.
  EXPECT_NE(c2.renameCluster(c2.clusters()[0].id, "after").journalId, 0);
  EXPECT_EQ(integrity(*p1), "ok");
}
