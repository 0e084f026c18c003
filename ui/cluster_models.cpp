#include "ui/cluster_models.h"

#include <QDataStream>
#include <QMimeData>

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

#include "core/project/project.h"
#include "core/project/queries.h"

namespace reef::ui {

const char* const kSequenceMime = "application/x-reefsearch-sequences";

// --- clusters --------------------------------------------------------------------------------

ClusterListModel::ClusterListModel(QObject* parent) : QAbstractListModel(parent) {}

void ClusterListModel::reloadClasses() {
  m_classes.clear();
  if (!m_curation) return;
  for (const auto& c : m_curation->classes())
    m_classes.insert(c.id, {QString::fromStdString(c.name), QColor(QString::fromStdString(c.color))});
}

void ClusterListModel::load(Project* project, Curation* curation) {
  beginResetModel();
  m_project = project;
  m_curation = curation;
  m_rows.clear();
  m_rowOf.clear();
  m_reps.clear();
  if (m_curation) {
    m_rows = m_curation->clusters();
    for (size_t i = 0; i < m_rows.size(); ++i) m_rowOf.insert(m_rows[i].id, static_cast<int>(i));
    // Representatives are read when a tile first asks for them (PatchIdsRole): a view paints only
    // what is on screen, so opening a million-sequence clustering reads no members at all.
  }
  reloadClasses();
  endResetModel();
}

QVariantList ClusterListModel::representatives(std::int64_t clusterId) { return representativesOf(clusterId); }

QVariantList ClusterListModel::representativesOf(std::int64_t clusterId) const {
  // Four members spread over the cluster (by sequence id), read without reading the whole cluster.
  QVariantList reps;
  for (std::int64_t p : representativePatches(*m_project, clusterId, 4)) reps << QVariant::fromValue<qint64>(p);
  return reps;
}

ClusterRow ClusterListModel::fetch(std::int64_t id) { return m_curation->cluster(id); }

void ClusterListModel::apply(const EditResult& r) {
  if (!m_curation) return;
  if (r.classesChanged) reloadClasses();
  // Removed rows, from the bottom up so earlier row numbers stay valid.
  std::vector<int> removed;
  for (auto id : r.removedClusters) {
    int row = rowOf(id);
    if (row >= 0) removed.push_back(row);
  }
  std::sort(removed.rbegin(), removed.rend());
  for (int row : removed) {
    beginRemoveRows(QModelIndex(), row, row);
    m_reps.remove(m_rows[static_cast<size_t>(row)].id);
    m_rows.erase(m_rows.begin() + row);
    endRemoveRows();
  }
  if (!removed.empty()) {
    m_rowOf.clear();
    for (size_t i = 0; i < m_rows.size(); ++i) m_rowOf.insert(m_rows[i].id, static_cast<int>(i));
  }
  // Added rows at the end.
  for (auto id : r.addedClusters) {
    if (rowOf(id) >= 0) continue;
    int row = static_cast<int>(m_rows.size());
    beginInsertRows(QModelIndex(), row, row);
    m_rows.push_back(fetch(id));
    m_rowOf.insert(id, row);
    m_reps.insert(id, representatives(id));
    endInsertRows();
  }
  for (auto id : r.changedClusters) {
    int row = rowOf(id);
    if (row < 0) continue;
    m_rows[static_cast<size_t>(row)] = fetch(id);
    if (r.membersChanged) m_reps.insert(id, representatives(id));
    QModelIndex i = index(row);
    Q_EMIT dataChanged(i, i);
  }
  if (r.classesChanged && !m_rows.empty()) {
    for (size_t i = 0; i < m_rows.size(); ++i) m_rows[i].classId = m_rows[i].classId && m_classes.contains(m_rows[i].classId) ? m_rows[i].classId : 0;
    Q_EMIT dataChanged(index(0), index(static_cast<int>(m_rows.size()) - 1));
  }
}

int ClusterListModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : static_cast<int>(m_rows.size());
}

int ClusterListModel::rowOf(std::int64_t clusterId) const { return m_rowOf.value(clusterId, -1); }

std::int64_t ClusterListModel::idAt(int row) const {
  return row >= 0 && row < static_cast<int>(m_rows.size()) ? m_rows[static_cast<size_t>(row)].id : 0;
}

QString ClusterListModel::className(std::int64_t classId) const { return m_classes.value(classId).first; }
QColor ClusterListModel::classColor(std::int64_t classId) const { return m_classes.value(classId).second; }

QVariant ClusterListModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || index.row() >= static_cast<int>(m_rows.size())) return QVariant();
  const ClusterRow& c = m_rows[static_cast<size_t>(index.row())];
  switch (role) {
    case Qt::DisplayRole:
      return c.name.empty() ? QStringLiteral("#%1").arg(c.id) : QString::fromStdString(c.name);
    case Qt::ToolTipRole:
      return QStringLiteral("cluster %1: %2 sequences%3%4%5")
          .arg(c.id)
          .arg(c.size)
          .arg(c.classId ? QStringLiteral(", class ") + className(c.classId) : QString())
          .arg(c.reviewed ? QStringLiteral(", reviewed") : QString())
          .arg(c.junk ? QStringLiteral(", discarded") : QString());
    case IdRole: return QVariant::fromValue<qint64>(c.id);
    case SizeRole: return QVariant::fromValue<qint64>(c.size);
    case ClassIdRole: return QVariant::fromValue<qint64>(c.classId);
    case ClassNameRole: return c.classId ? className(c.classId) : QString();
    case ClassColorRole: return c.classId ? classColor(c.classId) : QColor();
    case ReviewedRole: return c.reviewed;
    case JunkRole: return c.junk;
    case PatchIdsRole: {
      auto it = m_reps.constFind(c.id);
      if (it != m_reps.constEnd()) return *it;
      const QVariantList reps = representativesOf(c.id);
      m_reps.insert(c.id, reps);
      return reps;
    }
    default: return QVariant();
  }
}

Qt::ItemFlags ClusterListModel::flags(const QModelIndex& index) const {
  if (!index.isValid()) return Qt::NoItemFlags;
  return Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsDropEnabled;
}

QStringList ClusterListModel::mimeTypes() const { return {QString::fromLatin1(kSequenceMime)}; }

bool ClusterListModel::canDropMimeData(const QMimeData* data, Qt::DropAction, int, int, const QModelIndex& parent) const {
  return parent.isValid() && data->hasFormat(QString::fromLatin1(kSequenceMime));
}

bool ClusterListModel::dropMimeData(const QMimeData* data, Qt::DropAction, int, int, const QModelIndex& parent) {
  if (!parent.isValid() || !data->hasFormat(QString::fromLatin1(kSequenceMime))) return false;
  QByteArray bytes = data->data(QString::fromLatin1(kSequenceMime));
  QDataStream in(&bytes, QIODevice::ReadOnly);
  QVector<qint64> seqs;
  in >> seqs;
  if (seqs.isEmpty()) return false;
  // The edit goes through the undo stack (the workbench listens); the model changes by apply().
  Q_EMIT sequencesDropped(seqs, idAt(parent.row()));
  return false;  // the view must not remove anything itself
}

// --- sequences -------------------------------------------------------------------------------

SequenceListModel::SequenceListModel(QObject* parent) : QAbstractListModel(parent) {}

void SequenceListModel::setProject(Project* project) {
  beginResetModel();
  m_project = project;
  m_clusters.clear();
  m_items.clear();
  endResetModel();
}

void SequenceListModel::showClusters(const std::vector<std::int64_t>& clusters) {
  beginResetModel();
  m_clusters = clusters;
  reload();
  endResetModel();
}

void SequenceListModel::reload() {
  m_items.clear();
  if (!m_project || m_clusters.empty()) return;
  for (const SequenceTile& t : sequenceTiles(*m_project, m_clusters)) {
    Item it;
    it.id = t.id;
    it.cluster = t.cluster;
    it.firstFrame = t.firstFrame;
    it.source = QString::fromStdString(t.source);
    for (std::int64_t p : t.patches) it.patches << QVariant::fromValue<qint64>(p);
    m_items.push_back(std::move(it));
  }
  if (m_orderer && m_items.size() > 1) {
    std::vector<std::int64_t> ids;
    ids.reserve(m_items.size());
    for (auto& it : m_items) ids.push_back(it.id);
    std::vector<std::int64_t> order;
    try {
      order = m_orderer(ids);
    } catch (const std::exception&) {
      return;  // keep id order when the embeddings cannot be read
    }
    std::unordered_map<std::int64_t, size_t> rank;
    for (size_t i = 0; i < order.size(); ++i) rank[order[i]] = i;
    std::stable_sort(m_items.begin(), m_items.end(), [&](const Item& a, const Item& b) {
      auto ra = rank.find(a.id), rb = rank.find(b.id);
      size_t x = ra == rank.end() ? order.size() : ra->second, y = rb == rank.end() ? order.size() : rb->second;
      return x < y;
    });
  }
}

void SequenceListModel::apply(const EditResult& r) {
  if (!r.membersChanged) return;  // names, classes, marks: the filmstrips stay as they are
  bool touched = false;
  for (auto id : m_clusters) {
    if (std::find(r.changedClusters.begin(), r.changedClusters.end(), id) != r.changedClusters.end() ||
        std::find(r.removedClusters.begin(), r.removedClusters.end(), id) != r.removedClusters.end())
      touched = true;
  }
  if (!touched) return;
  std::vector<std::int64_t> keep;
  for (auto id : m_clusters)
    if (std::find(r.removedClusters.begin(), r.removedClusters.end(), id) == r.removedClusters.end()) keep.push_back(id);
  // Members moved in or out: row-wise removal/insertion keeps the selection of the others.
  std::vector<Item> before = std::move(m_items);
  m_clusters = keep;
  reload();
  std::vector<Item> after = std::move(m_items);
  m_items = std::move(before);
  std::unordered_set<std::int64_t> now;
  for (auto& it : after) now.insert(it.id);
  // Removed rows in contiguous runs, bottom up (one signal per run, not per row).
  for (int row = static_cast<int>(m_items.size()) - 1; row >= 0;) {
    if (now.count(m_items[static_cast<size_t>(row)].id)) {
      --row;
      continue;
    }
    int last = row;
    while (row >= 0 && !now.count(m_items[static_cast<size_t>(row)].id)) --row;
    beginRemoveRows(QModelIndex(), row + 1, last);
    m_items.erase(m_items.begin() + row + 1, m_items.begin() + last + 1);
    endRemoveRows();
  }
  std::unordered_set<std::int64_t> had;
  for (auto& it : m_items) had.insert(it.id);
  // New rows appended in one run.
  std::vector<Item> added;
  for (auto& it : after)
    if (!had.count(it.id)) added.push_back(it);
  if (!added.empty()) {
    int row = static_cast<int>(m_items.size());
    beginInsertRows(QModelIndex(), row, row + static_cast<int>(added.size()) - 1);
    for (auto& it : added) m_items.push_back(std::move(it));
    endInsertRows();
  }
  // Cluster ids of kept rows may have changed (moved between two shown clusters).
  std::unordered_map<std::int64_t, std::int64_t> clusterNow;
  for (auto& a : after) clusterNow[a.id] = a.cluster;
  for (size_t i = 0; i < m_items.size(); ++i) {
    auto c = clusterNow.find(m_items[i].id);
    if (c != clusterNow.end() && c->second != m_items[i].cluster) {
      m_items[i].cluster = c->second;
      QModelIndex ix = index(static_cast<int>(i));
      Q_EMIT dataChanged(ix, ix);
    }
  }
}

int SequenceListModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : static_cast<int>(m_items.size());
}

QVariant SequenceListModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || index.row() >= static_cast<int>(m_items.size())) return QVariant();
  const Item& it = m_items[static_cast<size_t>(index.row())];
  switch (role) {
    case Qt::DisplayRole:
      return it.patches.size() == 1 ? QStringLiteral("seq %1 · 1 patch").arg(it.id)
                                    : QStringLiteral("seq %1 · %2 patches").arg(it.id).arg(it.patches.size());
    case Qt::ToolTipRole:
      return QStringLiteral("sequence %1 in cluster %2\n%3, frame %4").arg(it.id).arg(it.cluster).arg(it.source).arg(it.firstFrame);
    case IdRole: return QVariant::fromValue<qint64>(it.id);
    case ClusterIdRole: return QVariant::fromValue<qint64>(it.cluster);
    case PatchIdsRole: return it.patches;
    case SizeRole: return it.patches.size();
    case FrameRole: return QVariant::fromValue<qint64>(it.firstFrame);
    case SourceRole: return it.source;
    case SlotsRole: {
      int widest = 1;
      for (const Item& other : m_items) widest = std::max(widest, std::min(3, static_cast<int>(other.patches.size())));
      return widest;
    }
    default: return QVariant();
  }
}

Qt::ItemFlags SequenceListModel::flags(const QModelIndex& index) const {
  if (!index.isValid()) return Qt::NoItemFlags;
  return Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsDragEnabled;
}

QStringList SequenceListModel::mimeTypes() const { return {QString::fromLatin1(kSequenceMime)}; }

QMimeData* SequenceListModel::mimeData(const QModelIndexList& indexes) const {
  QVector<qint64> seqs;
  for (const auto& i : indexes)
    if (i.isValid()) seqs << m_items[static_cast<size_t>(i.row())].id;
  QByteArray bytes;
  QDataStream out(&bytes, QIODevice::WriteOnly);
  out << seqs;
  auto* mime = new QMimeData;
  mime->setData(QString::fromLatin1(kSequenceMime), bytes);
  return mime;
}

}  // namespace reef::ui
