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
  // The mosaic's side in pixels (the workbench's zoom: Ctrl+wheel, Ctrl++ / Ctrl+-); the tile is the
  // mosaic with a margin and one line of text.
  void setMosaicSide(int side) { m_side = side; }
  // The tile sequences being dragged would drop onto (lit while the drag hovers it; invalid: none).
  void setDropTarget(const QModelIndex& index) { m_dropTarget = index; }
  QModelIndex dropTarget() const { return m_dropTarget; }
  int mosaicSide() const { return m_side; }
  QSize tileSize() const { return QSize(m_side + (m_side >= 96 ? 20 : 8), m_side + (m_side >= 96 ? 44 : 26)); }

 private:
  ThumbnailLoader* m_loader;
  int m_side = 128;
  QPersistentModelIndex m_dropTarget;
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
