#include "ui/thumbnail_loader.h"

#include <QMetaObject>

#include <memory>

#include "core/project/project.h"
#include "core/project/queries.h"

namespace reef::ui {

ThumbnailLoader::ThumbnailLoader(QObject* parent, qint64 cacheBytes) : QObject(parent) {
  m_cache.setMaxCost(static_cast<int>(std::min<qint64>(cacheBytes, std::numeric_limits<int>::max())));
  m_thread = std::thread([this] { run(); });
}

ThumbnailLoader::~ThumbnailLoader() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
  }
  m_wake.notify_all();
  m_thread.join();
}

void ThumbnailLoader::setProject(const QString& path) {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_path = path.toStdString();
    ++m_generation;
    m_queue.clear();
    m_queued.clear();
  }
  m_cache.clear();
  m_wake.notify_all();
}

QImage ThumbnailLoader::patch(qint64 patchId) {
  if (QImage* img = m_cache.object(patchId)) return *img;
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    if (m_queued.count(patchId)) {
      // Already queued: move it to the front (it is wanted now).
      auto it = std::find(m_queue.begin(), m_queue.end(), patchId);
      if (it != m_queue.end()) m_queue.erase(it);
    } else {
      m_queued.insert(patchId);
    }
    m_queue.push_front(patchId);
    while (m_queue.size() > kMaxQueue) {
      m_queued.erase(m_queue.back());
      m_queue.pop_back();
    }
  }
  m_wake.notify_one();
  return QImage();
}

void ThumbnailLoader::clearQueue() {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_queue.clear();
  m_queued.clear();
}

int ThumbnailLoader::pending() {
  std::lock_guard<std::mutex> lock(m_mutex);
  return static_cast<int>(m_queue.size());
}

void ThumbnailLoader::deliver(qint64 patchId, const QImage& image) {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_queued.erase(patchId);
  }
  if (!image.isNull()) m_cache.insert(patchId, new QImage(image), static_cast<int>(image.sizeInBytes()));
  Q_EMIT loaded(patchId);
}

void ThumbnailLoader::run() {
  std::unique_ptr<Project> db;  // this thread's own read-only connection
  std::string openPath;
  std::uint64_t openGeneration = 0;
  for (;;) {
    qint64 id = 0;
    std::string path;
    std::uint64_t generation = 0;
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      m_wake.wait(lock, [this] { return m_stop || (!m_queue.empty() && !m_path.empty()); });
      if (m_stop) return;
      id = m_queue.front();
      m_queue.pop_front();
      path = m_path;
      generation = m_generation;
    }
    QImage image;
    try {
      if (!db || openPath != path || openGeneration != generation) {
        db.reset();
        db = Project::open(path, OpenMode::ReadOnly);
        openPath = path;
        openGeneration = generation;
      }
      const std::vector<unsigned char> bytes = patchImage(*db, static_cast<std::int64_t>(id));
      if (!bytes.empty()) {
        image = QImage::fromData(bytes.data(), static_cast<int>(bytes.size()));
        if (!image.isNull()) image = image.convertToFormat(QImage::Format_RGB32);
      }
    } catch (const std::exception&) {
      db.reset();  // the next request reopens; a missing patch paints as a placeholder
    }
    QMetaObject::invokeMethod(this, [this, id, image, generation] {
      {
        std::lock_guard<std::mutex> lock(m_mutex);
        if (generation != m_generation) return;  // a project switch happened meanwhile
      }
      deliver(id, image);
    }, Qt::QueuedConnection);
  }
}

}  // namespace reef::ui
