#pragma once
// Internal to core/cluster: a fixed pool of worker threads for the data-parallel loops of the
// clustering (neighbour searches, list updates). Not part of the module's API.
//
// The calling thread is worker 0 and takes part in every loop, so a pool of 1 runs everything on
// the caller. One loop at a time: parallelFor() must not be called concurrently or recursively.

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace reef::cluster_internal {

class ThreadPool {
 public:
  // threads <= 0: std::thread::hardware_concurrency() (at least 1).
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return m_size; }

  // Calls fn(item, worker) for every item in [0, items), items handed out dynamically; worker is in
  // [0, size()). Returns when all items are done. If fn throws, the remaining items are skipped and
  // the first exception is rethrown here, on the calling thread.
  void parallelFor(std::int64_t items, const std::function<void(std::int64_t, int)>& fn);

 private:
  void workerMain(int worker);
  void runItems(int worker);

  int m_size = 1;
  std::vector<std::thread> m_threads;
  std::mutex m_mutex;
  std::condition_variable m_wake;
  std::condition_variable m_done;
  std::uint64_t m_generation = 0;
  int m_busy = 0;
  bool m_stop = false;
  const std::function<void(std::int64_t, int)>* m_fn = nullptr;
  std::int64_t m_items = 0;
  std::int64_t m_next = 0;  // guarded by m_mutex (items are coarse; a lock per item is cheap)
  std::exception_ptr m_error;
};

}  // namespace reef::cluster_internal
