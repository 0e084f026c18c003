#pragma once
// Item models of the merge workbench. Both read through the workbench's project connection on the
// GUI thread and are updated by row signals from an EditResult (no reset on an edit).

#include <QAbstractListModel>
#include <QColor>
#include <QHash>
#include <QVector>

#include <cstdint>
#include <functional>
#include <vector>

#include "core/project/curation.h"

namespace reef {
class Project;
}

namespace reef::ui {

enum WorkbenchRole {
  IdRole = Qt::UserRole + 1,
  SizeRole,
  ClassIdRole,
  ClassNameRole,
  ClassColorRole,
  ReviewedRole,
  JunkRole,
  PatchIdsRole,   // QVariantList of patch ids to paint (cluster: representatives; sequence: all patches)
  ClusterIdRole,  // sequence model: the cluster the sequence is in
  FrameRole,      // sequence model: first frame index
  SourceRole,     // sequence model: source path
  SlotsRole,      // sequence model: thumbnails the widest sequence of the list shows (1-3; uniform tile width)
};

// One row per cluster of the current clustering.
class ClusterListModel : public QAbstractListModel {
  Q_OBJECT
 public:
  explicit ClusterListModel(QObject* parent = nullptr);

  // (Re)loads everything: the only reset, used when a project is opened.
  void load(Project* project, Curation* curation);
  // Applies what an edit, undo or redo changed, with row signals.
  void apply(const EditResult& result);

  int rowCount(const QModelIndex& parent = QModelIndex()) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  Qt::ItemFlags flags(const QModelIndex& index) const override;
  QStringList mimeTypes() const override;
  bool canDropMimeData(const QMimeData* data, Qt::DropAction action, int row, int column, const QModelIndex& parent) const override;
  bool dropMimeData(const QMimeData* data, Qt::DropAction action, int row, int column, const QModelIndex& parent) override;
  Qt::DropActions supportedDropActions() const override { return Qt::MoveAction; }

  int rowOf(std::int64_t clusterId) const;
  std::int64_t idAt(int row) const;
  const ClusterRow& clusterAt(int row) const { return m_rows[static_cast<size_t>(row)]; }
  QString className(std::int64_t classId) const;
  QColor classColor(std::int64_t classId) const;

 Q_SIGNALS:
  // Sequences dropped on a cluster tile (from the sequence view).
  void sequencesDropped(const QVector<qint64>& sequences, qint64 cluster);

 private:
  void reloadClasses();
  ClusterRow fetch(std::int64_t id);
  QVariantList representatives(std::int64_t clusterId);
  QVariantList representativesOf(std::int64_t clusterId) const;

  Project* m_project = nullptr;
  Curation* m_curation = nullptr;
  std::vector<ClusterRow> m_rows;
  QHash<qint64, int> m_rowOf;
  QHash<qint64, QPair<QString, QColor>> m_classes;
  mutable QHash<qint64, QVariantList> m_reps;  // filled as tiles ask (data() reads them lazily)
};

// The sequences of the selected clusters.
class SequenceListModel : public QAbstractListModel {
  Q_OBJECT
 public:
  explicit SequenceListModel(QObject* parent = nullptr);
  void setProject(Project* project);
  // Orders the shown sequences (e.g. most atypical first); identity when unset.
  void setOrderer(std::function<std::vector<std::int64_t>(const std::vector<std::int64_t>&)> orderer) {
    m_orderer = std::move(orderer);
  }
  // Shows the members of these clusters (a reset: the whole content changes).
  void showClusters(const std::vector<std::int64_t>& clusters);
  const std::vector<std::int64_t>& clusters() const { return m_clusters; }
  // Re-reads after an edit that touched any shown cluster.
  void apply(const EditResult& result);

  int rowCount(const QModelIndex& parent = QModelIndex()) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  Qt::ItemFlags flags(const QModelIndex& index) const override;
  QStringList mimeTypes() const override;
  QMimeData* mimeData(const QModelIndexList& indexes) const override;
  Qt::DropActions supportedDragActions() const override { return Qt::MoveAction; }

  std::int64_t sequenceAt(int row) const { return m_items[static_cast<size_t>(row)].id; }

 private:
  struct Item {
    std::int64_t id = 0;
    std::int64_t cluster = 0;
    std::int64_t firstFrame = 0;
    QString source;
    QVariantList patches;
  };
  void reload();
  Project* m_project = nullptr;
  std::vector<std::int64_t> m_clusters;
  std::vector<Item> m_items;
  std::function<std::vector<std::int64_t>(const std::vector<std::int64_t>&)> m_orderer;
};

extern const char* const kSequenceMime;

}  // namespace reef::ui
