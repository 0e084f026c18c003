#include "core/cluster/parallel.h"

namespace reef::cluster_internal {

ThreadPool::ThreadPool(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::thread::hardware_concurrency());
  m_size = threads < 1 ? 1 : threads;
  m_threads.reserve(static_cast<size_t>(m_size - 1));
  for (int w = 1; w < m_size; ++w) m_threads.emplace_back([this, w] { workerMain(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
  }
  m_wake.notify_all();
  for (auto& t : m_threads) t.join();
}

void ThreadPool::runItems(int worker) {
  for (;;) {
    std::int64_t item;
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      if (m_next >= m_items || m_error) return;
      item = m_next++;
    }
    try {
      (*m_fn)(item, worker);
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_mutex);
      if (!m_error) m_error = std::current_exception();
    }
  }
}

void ThreadPool::workerMain(int worker) {
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_wake.wait(lock, [&] { return m_stop || m_generation != seen; });
      if (m_stop) return;
      seen = m_generation;
    }
    runItems(worker);
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      --m_busy;
    }
    m_done.notify_one();
  }
}

void ThreadPool::parallelFor(std::int64_t items, const std::function<void(std::int64_t, int)>& fn) {
  if (items <= 0) return;
  if (m_size == 1 || items == 1) {
    for (std::int64_t i = 0; i < items; ++i) fn(i, 0);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_fn = &fn;
    m_items = items;
    m_next = 0;
    m_error = nullptr;
    m_busy = m_size - 1;
    ++m_generation;
  }
  m_wake.notify_all();
  runItems(0);
  std::exception_ptr error;
  {
    std::unique_lock<std::mutex> lock(m_mutex);
    m_done.wait(lock, [&] { return m_busy == 0; });
    error = m_error;
    m_error = nullptr;
    m_fn = nullptr;
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace reef::cluster_internal
