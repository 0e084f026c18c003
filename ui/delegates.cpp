#include "ui/delegates.h"

#include <QAbstractItemView>
#include <QItemSelectionModel>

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
  const int side = m_side, cell = side / 2;
  QRect mosaic(r.x() + (r.width() - side) / 2, r.y() + (side >= 96 ? 6 : 3), side, side);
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
    const int b = side >= 96 ? 18 : 12;
    QRect badge(mosaic.right() - b - 2, mosaic.y() + 2, b, b);
    p->setRenderHint(QPainter::Antialiasing);
    p->setBrush(QColor(30, 150, 60));
    p->setPen(Qt::NoPen);
    p->drawEllipse(badge);
    p->setPen(QPen(Qt::white, 2));
    const double u = b / 18.0;  // the tick, drawn for an 18-pixel badge
    p->drawLine(QPointF(badge.x() + 4 * u, badge.y() + 9 * u), QPointF(badge.x() + 8 * u, badge.y() + 13 * u));
    p->drawLine(QPointF(badge.x() + 8 * u, badge.y() + 13 * u), QPointF(badge.x() + 14 * u, badge.y() + 5 * u));
  }
  if (m_dropTarget.isValid() && m_dropTarget == index) {
    p->fillRect(option.rect, QColor(40, 170, 80, 60));
    p->setPen(QPen(QColor(40, 170, 80), 4));
    p->drawRect(option.rect.adjusted(2, 2, -3, -3));
  }
  // With several clusters selected, M merges them into the current one: say which on its tile.
  if (const auto* view = qobject_cast<const QAbstractItemView*>(option.widget)) {
    if (view->currentIndex() == index && view->selectionModel() && view->selectionModel()->isSelected(index) &&
        view->selectionModel()->selectedIndexes().size() > 1) {
      const QString tag = m_side >= 96 ? QObject::tr("M merges here") : QObject::tr("M");
      const int bandHeight = std::min(22, mosaic.height() / 3);
      QRect band(mosaic.x(), mosaic.bottom() - bandHeight, mosaic.width(), bandHeight);
      p->fillRect(band, QColor(255, 200, 0, 235));
      p->setPen(QPen(QColor(255, 200, 0), 3));
      p->drawRect(mosaic.adjusted(-1, -1, 0, 0));
      p->setPen(Qt::black);
      QFont f = option.font;
      f.setBold(true);
      p->setFont(f);
      p->drawText(band, Qt::AlignCenter, tag);
      p->setFont(option.font);
    }
  }
  QRect text(r.x() + 4, mosaic.bottom() + 4, r.width() - 8, r.bottom() - mosaic.bottom() - 4);
  QString className = index.data(ClassNameRole).toString();
  QString line = QStringLiteral("%1 · %2").arg(index.data(Qt::DisplayRole).toString()).arg(index.data(SizeRole).toLongLong());
  // A cluster named after its class (an import makes one per class) says the name once.
  if (!className.isEmpty() && className != index.data(Qt::DisplayRole).toString()) line += QStringLiteral(" · ") + className;
  QFont font = option.font;
  if (m_side < 96) {
    // Small tiles: the id (T and the messages name clusters by it) and, where it fits, the size, in
    // a smaller font; the rest is in the tooltip.
    font.setPointSizeF(std::max(6.5, font.pointSizeF() * 0.8));
    line = m_side >= 64 ? QStringLiteral("#%1 · %2").arg(index.data(IdRole).toLongLong()).arg(index.data(SizeRole).toLongLong())
                        : QStringLiteral("#%1").arg(index.data(IdRole).toLongLong());
  }
  p->setFont(font);
  p->setPen(option.state & QStyle::State_Selected ? option.palette.highlightedText().color() : option.palette.text().color());
  p->drawText(text, Qt::AlignHCenter | Qt::AlignTop, QFontMetrics(font).elidedText(line, Qt::ElideRight, text.width()));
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
