#pragma once
// keepFreedMemory(): glibc's allocator returns freed memory to the kernel (heap trimming, and mmap
// for blocks above a threshold it adjusts as it goes), so a loop that allocates and frees a frame's
// buffers (a 1080p float map is 8 MB) faults every page in again on each frame. Measured on a
// 1920x1080 frame with the classic backend (`reefsearch heatmap --repeat 20`, 2-core AMD EPYC):
// descriptor 43 -> 7 ms, upsample 15 -> 1.5 ms per frame. This keeps blocks up to 32 MB on the
// heap and the heap untrimmed up to 256 MB, process-wide; peak RSS is unchanged (memory is only
// kept, never taken), larger blocks are still mapped and unmapped. Idempotent; a no-op off glibc.
// Called by the engine CLI, the studio and SearchEngine (every per-frame path: heatmap, preview,
// DiveRuntime, steer). REEF_KEEP_FREED_MEMORY=0 leaves glibc's defaults (tests/bench/search/
// bench_realtime.py measures both in one run).

namespace reef {

void keepFreedMemory();

}  // namespace reef
