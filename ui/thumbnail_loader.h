#pragma once
// Patch thumbnails, decoded off the GUI thread into a byte-bounded cache (the Gwenview/nomacs way):
// views ask for a patch while painting; a miss queues a load and paints a placeholder. The newest
// requests are served first (what is on screen now), stale ones beyond a bound are dropped,
// duplicate requests are merged, and only QImage crosses threads. The worker has its own read-only
// database connection.

#include <QCache>
#include <QImage>
#include <QObject>
#include <QString>

#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <unordered_set>

namespace reef::ui {

class ThumbnailLoader : public QObject {
  Q_OBJECT
 public:
  // cacheBytes bounds the decoded images held (default 96 MiB: ~2,000 patches of 128x128).
  explicit ThumbnailLoader(QObject* parent = nullptr, qint64 cacheBytes = 96ll << 20);
  ~ThumbnailLoader() override;

  // Points the loader at a project file (empty: none). Clears the cache and the queue.
  void setProject(const QString& path);
  // The decoded patch if cached; otherwise a null image and the load is queued.
  QImage patch(qint64 patchId);
  // True when the patch is in the cache (no load queued).
  bool isCached(qint64 patchId) const { return m_cache.contains(patchId); }
  // Drops every queued request (e.g. when the view changes completely).
  void clearQueue();
  qint64 cachedBytes() const { return m_cache.totalCost(); }
  int pending();

 Q_SIGNALS:
  // A patch finished loading (emitted on the GUI thread).
  void loaded(qint64 patchId);

 private:
  void run();
  void deliver(qint64 patchId, const QImage& image);

  QCache<qint64, QImage> m_cache;
  std::mutex m_mutex;
  std::condition_variable m_wake;
  std::deque<qint64> m_queue;  // newest at the front
  std::unordered_set<qint64> m_queued;
  std::string m_path;
  std::uint64_t m_generation = 0;
  bool m_stop = false;
  std::thread m_thread;
  static constexpr size_t kMaxQueue = 600;
};

}  // namespace reef::ui
