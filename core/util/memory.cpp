#include "core/util/memory.h"

#include <atomic>
#include <cstddef>  // defines __GLIBC__ through <features.h> on glibc
#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace reef {

void keepFreedMemory() {
#if defined(__GLIBC__)
  static std::atomic<bool> done{false};
  if (done.exchange(true)) return;
  if (const char* off = std::getenv("REEF_KEEP_FREED_MEMORY"); off && std::strcmp(off, "0") == 0) return;
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
#endif
}

}  // namespace reef
