#pragma once
// The crash-safety writers' state line (reef_edit_stream and reef_gui_edit_stream): after each
// edit call returned, one line "<step> <journal max id> <journal entries with undone = 0>
// <snapshot hash>" appended to the log and fsynced. The hash is FNV-1a 64 of snapshotText();
// kill_harness.py computes the same text in Python (snapshot_text()).

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <utility>

#include "core/project/project.h"
#include "core/store/database.h"
#include "core/util/error.h"

namespace reef::testing {


// Everything a curation edit can change, one row per line, one "--" line after each table.
// Keep in step with snapshot_text() in kill_harness.py.
inline std::string snapshotText(Database& db, std::int64_t clustering) {
  const std::string c = std::to_string(clustering);
  const std::pair<std::string, int> queries[] = {
      {"SELECT id, name, coalesce(class_id, 0), reviewed, junk, label FROM clusters WHERE clustering_id = " + c +
           " ORDER BY id", 6},
      {"SELECT sequence_id, cluster_id FROM cluster_members WHERE clustering_id = " + c + " ORDER BY sequence_id", 2},
      {"SELECT id, name, color FROM classes ORDER BY id", 3},
      {"SELECT a, b, kind FROM cluster_links WHERE clustering_id = " + c + " ORDER BY a, b, kind", 3},
  };
  std::ostringstream out;
  ReadTransaction rt(db);
  for (const auto& [sql, columns] : queries) {
    auto& q = db.prepare(sql);
    while (q.step()) {
      out << q.text(0);
      for (int i = 1; i < columns; ++i) out << "," << q.text(i);
      out << "\n";
    }
    q.reset();
    out << "--\n";
  }
  return out.str();
}

inline std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : s) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  return h;
}

inline void appendLine(int fd, const std::string& line) {
  const char* p = line.data();
  size_t left = line.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    REEF_CHECK(n > 0, "log: write failed (", std::strerror(errno), ")");
    p += n;
    left -= static_cast<size_t>(n);
  }
  REEF_CHECK(::fsync(fd) == 0, "log: fsync failed (", std::strerror(errno), ")");
}

inline std::string stateLine(Project& p, std::int64_t clustering, long step) {
  Database& db = p.db();
  std::int64_t maxId, done;
  std::string text;
  {
    ReadTransaction rt(db);  // the three reads see one state
    maxId = db.queryInt("SELECT coalesce(max(id), 0) FROM journal");
    done = db.queryInt("SELECT count(*) FROM journal WHERE undone = 0");
    text = snapshotText(db, clustering);
  }
  char buf[128];
  std::snprintf(buf, sizeof buf, "%ld %" PRId64 " %" PRId64 " %016" PRIx64 "\n", step, maxId, done, fnv1a(text));
  return buf;
}


// Opens LOG for appending lines (truncated first).
inline int openLog(const std::string& path) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  REEF_CHECK(fd >= 0, path, ": cannot open the log (", std::strerror(errno), ")");
  return fd;
}

}  // namespace reef::testing
