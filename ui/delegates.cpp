#include "ui/delegates.h"

#include <algorithm>
#include <vector>

#include <QApplication>
#include <QPainter>

#include "ui/cluster_models.h"
#include "ui/thumbnail_loader.h"

namespace reef::ui {

namespace {

void drawPatch(QPainter* p, ThumbnailLoader* loader, qint64 patchId, const QRect& r) {
  QImage img = loader->patch(patchId);
  if (img.isNull()) {
    p->fillRect(r, QColor(40, 60, 75));
  } else {
    p->drawImage(r, img);
  }
}

void drawSelection(QPainter* p, const QStyleOptionViewItem& option) {
  if (option.state & QStyle::State_Selected) {
    p->fillRect(option.rect, option.palette.highlight().color().lighter(160));
    p->setPen(QPen(option.palette.highlight().color(), 3));
    p->drawRect(option.rect.adjusted(1, 1, -2, -2));
  } else if (option.state & QStyle::State_MouseOver) {
    p->fillRect(option.rect, option.palette.alternateBase());
  }
  if (option.state & QStyle::State_HasFocus) {
    p->setPen(QPen(option.palette.highlight().color().darker(130), 1, Qt::DashLine));
    p->drawRect(option.rect.adjusted(3, 3, -4, -4));
  }
}

}  // namespace

ClusterDelegate::ClusterDelegate(ThumbnailLoader* loader, QObject* parent) : QStyledItemDelegate(parent), m_loader(loader) {}

QSize ClusterDelegate::sizeHint(const QStyleOptionViewItem&, const QModelIndex&) const { return tileSize(); }

void ClusterDelegate::paint(QPainter* p, const QStyleOptionViewItem& option, const QModelIndex& index) const {
  p->save();
  drawSelection(p, option);
  const QRect r = option.rect;
  const int side = 128, cell = side / 2;
  QRect mosaic(r.x() + (r.width() - side) / 2, r.y() + 6, side, side);
  QVariantList patches = index.data(PatchIdsRole).toList();
  for (int i = 0; i < 4; ++i) {
    QRect c(mosaic.x() + (i % 2) * cell, mosaic.y() + (i / 2) * cell, cell, cell);
    if (i < patches.size()) drawPatch(p, m_loader, patches[i].toLongLong(), c);
    else p->fillRect(c, QColor(225, 225, 225));
  }
  QColor classColor = index.data(ClassColorRole).value<QColor>();
  if (classColor.isValid()) {
    p->setPen(QPen(classColor, 5));
    p->drawRect(mosaic.adjusted(-2, -2, 1, 1));
  }
  if (index.data(JunkRole).toBool()) {
    p->fillRect(mosaic, QColor(255, 255, 255, 150));
    p->setPen(QPen(QColor(180, 0, 0), 3));
    p->drawLine(mosaic.topLeft(), mosaic.bottomRight());
  }
  if (index.data(ReviewedRole).toBool()) {
    QRect badge(mosaic.right() - 20, mosaic.y() + 2, 18, 18);
    p->setRenderHint(QPainter::Antialiasing);
    p->setBrush(QColor(30, 150, 60));
    p->setPen(Qt::NoPen);
    p->drawEllipse(badge);
    p->setPen(QPen(Qt::white, 2));
    p->drawLine(badge.x() + 4, badge.y() + 9, badge.x() + 8, badge.y() + 13);
    p->drawLine(badge.x() + 8, badge.y() + 13, badge.x() + 14, badge.y() + 5);
  }
  QRect text(r.x() + 4, mosaic.bottom() + 4, r.width() - 8, r.bottom() - mosaic.bottom() - 4);
  QString className = index.data(ClassNameRole).toString();
  QString line = QStringLiteral("%1 · %2").arg(index.data(Qt::DisplayRole).toString()).arg(index.data(SizeRole).toLongLong());
  if (!className.isEmpty()) line += QStringLiteral(" · ") + className;
  p->setPen(option.state & QStyle::State_Selected ? option.palette.highlightedText().color() : option.palette.text().color());
  p->drawText(text, Qt::AlignHCenter | Qt::AlignTop, option.fontMetrics.elidedText(line, Qt::ElideRight, text.width()));
  p->restore();
}

SequenceDelegate::SequenceDelegate(ThumbnailLoader* loader, QObject* parent) : QStyledItemDelegate(parent), m_loader(loader) {}

QSize SequenceDelegate::sizeHint(const QStyleOptionViewItem&, const QModelIndex& index) const {
  // As wide as the widest sequence of the list needs (one-patch imports: narrow tiles, more per row).
  const int slots = index.isValid() ? std::max(1, index.data(SlotsRole).toInt()) : 3;
  return QSize(std::max(150, slots * 72 + 12), 96);  // 150: room for "seq 12345 · 1 patch"
}

void SequenceDelegate::setPlaying(const QModelIndex& index, int step) {
  m_playing = index;
  m_step = step;
}

void SequenceDelegate::paint(QPainter* p, const QStyleOptionViewItem& option, const QModelIndex& index) const {
  p->save();
  drawSelection(p, option);
  const QRect r = option.rect;
  QVariantList patches = index.data(PatchIdsRole).toList();
  const int cell = 72;
  // first, (playing or middle), last; a sequence of one or two patches shows each once (a
  // single-patch sequence, e.g. an imported point, is one thumbnail, not three copies of it).
  const int n = patches.size();
  std::vector<int> picks;
  if (n >= 3) {
    const bool playing = m_playing.isValid() && m_playing == index;
    picks = {0, playing ? m_step % n : n / 2, n - 1};
  } else {
    for (int i = 0; i < n; ++i) picks.push_back(i);
  }
  for (std::size_t i = 0; i < picks.size(); ++i) {
    QRect c(r.x() + 6 + static_cast<int>(i) * cell, r.y() + 4, cell - 2, cell - 2);
    drawPatch(p, m_loader, patches[picks[i]].toLongLong(), c);
  }
  QRect text(r.x() + 6, r.y() + cell + 6, r.width() - 12, r.height() - cell - 6);
  p->setPen(option.state & QStyle::State_Selected ? option.palette.highlightedText().color() : option.palette.text().color());
  p->drawText(text, Qt::AlignLeft | Qt::AlignTop,
              option.fontMetrics.elidedText(index.data(Qt::DisplayRole).toString(), Qt::ElideRight, text.width()));
  p->restore();
}

}  // namespace reef::ui
