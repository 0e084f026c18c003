#pragma once
// Painting of cluster tiles (a 2x2 mosaic of representative patches, size, class colour and name,
// reviewed and discarded marks) and of sequence filmstrips (first ... last patch; the hovered one
// plays through its patches). Thumbnails come from the ThumbnailLoader: a miss paints a placeholder
// and the view repaints when the patch arrives.

#include <QStyledItemDelegate>

namespace reef::ui {

class ThumbnailLoader;

class ClusterDelegate : public QStyledItemDelegate {
  Q_OBJECT
 public:
  ClusterDelegate(ThumbnailLoader* loader, QObject* parent = nullptr);
  void paint(QPainter* painter, const QStyleOptionViewItem& option, const QModelIndex& index) const override;
  QSize sizeHint(const QStyleOptionViewItem& option, const QModelIndex& index) const override;
  static QSize tileSize() { return QSize(148, 172); }

 private:
  ThumbnailLoader* m_loader;
};

class SequenceDelegate : public QStyledItemDelegate {
  Q_OBJECT
 public:
  SequenceDelegate(ThumbnailLoader* loader, QObject* parent = nullptr);
  void paint(QPainter* painter, const QStyleOptionViewItem& option, const QModelIndex& index) const override;
  QSize sizeHint(const QStyleOptionViewItem& option, const QModelIndex& index) const override;
  // The hovered row plays: frame `step` of its patches is shown in the middle cell.
  void setPlaying(const QModelIndex& index, int step);

 private:
  ThumbnailLoader* m_loader;
  QPersistentModelIndex m_playing;
  int m_step = 0;
};

}  // namespace reef::ui
