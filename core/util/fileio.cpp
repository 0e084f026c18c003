#include "core/util/fileio.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/util/error.h"

namespace reef {

std::string readFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) REEF_FAIL(path, ": ", std::strerror(errno));
  REEF_CHECK(!S_ISDIR(st.st_mode), path, ": is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  REEF_CHECK(in, path, ": cannot open for reading (", std::strerror(errno), ")");
  std::ostringstream s;
  s << in.rdbuf();
  REEF_CHECK(!in.bad(), path, ": read error");
  return s.str();
}

void writeFileAtomic(const std::string& path, const std::string& bytes) {
  std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) REEF_FAIL(path, ": cannot write (", std::strerror(errno), ")");
  size_t off = 0;
  while (off < bytes.size()) {
    ssize_t w = ::write(fd, bytes.data() + off, bytes.size() - off);
    if (w < 0) {
      if (errno == EINTR) continue;
      int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      REEF_FAIL(path, ": write failed (", std::strerror(e), ")");
    }
    off += static_cast<size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    int e = errno;
    ::unlink(tmp.c_str());
    REEF_FAIL(path, ": write failed (", std::strerror(e), ")");
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    int e = errno;
    ::unlink(tmp.c_str());
    REEF_FAIL(path, ": cannot replace (", std::strerror(e), ")");
  }
}

bool pathExists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace reef
