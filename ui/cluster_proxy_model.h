#pragma once
// The workbench's cluster overview order and filter: a QSortFilterProxyModel over ClusterListModel.

#include <QHash>
#include <QSortFilterProxyModel>
#include <QString>

#include "ui/cluster_models.h"

namespace reef::ui {

// Sorting and filtering of the cluster overview (by size, id, class, reviewed; text search on
// name and class). The order is stable while the person works: each cluster's sort key (size, class,
// reviewed) is taken when the order is chosen, the model reloaded, or resort() asked (F5), so a merge
// that grows a cluster or a digit that labels one does not move the tiles under the person. Filters
// stay live (a cluster reviewed in "Not reviewed" leaves the view); clusters made since (a split, N)
// sort by their own key.
class ClusterProxyModel : public QSortFilterProxyModel {
 public:
  enum Sort { BySizeDesc, BySizeAsc, ById, ByClass, UnreviewedFirst, LeastCohesive, MostSimilar };
  enum Filter { All, Unreviewed, Unlabelled, Labelled, Discarded, Small };
  static constexpr int kFixedFilters = Small + 1;  // the filter box's entries before the per-class ones
  using QSortFilterProxyModel::QSortFilterProxyModel;

  void setSort(Sort s) {
    m_sort = s;
    resort();
  }
  // Takes every cluster's current key and sorts by it.
  void resort() {
    freeze();
    invalidate();
    sort(0);
  }
  // True when the kept order differs from what the current keys would give (a re-sort would move tiles).
  bool orderIsStale() const {
    if (!sourceModel()) return false;
    for (int r = 0; r < sourceModel()->rowCount(); ++r) {
      const QModelIndex i = sourceModel()->index(r, 0);
      auto it = m_frozen.constFind(i.data(IdRole).toLongLong());
      if (it != m_frozen.constEnd() && !sameForSort(it.value(), liveKey(i))) return true;
    }
    return false;
  }
  void setSourceModel(QAbstractItemModel* model) override {
    QSortFilterProxyModel::setSourceModel(model);
    connect(model, &QAbstractItemModel::modelAboutToBeReset, this, [this] { m_frozen.clear(); });
    connect(model, &QAbstractItemModel::modelReset, this, [this] { freeze(); });
  }
  void setFilter(Filter f) {
    m_filter = f;
    m_classFilter = 0;
    invalidateFilter();
  }
  // Shows only the clusters of one class.
  void setClassFilter(qint64 classId) {
    m_filter = All;
    m_classFilter = classId;
    invalidateFilter();
  }
  Sort sortMode() const { return m_sort; }
  // Per-cluster scores for the cohesion and similarity orders (higher = more cohesive / similar).
  void setScores(QHash<qint64, double> scores) {
    m_scores = std::move(scores);
    invalidate();
    sort(0);
  }
  void setText(const QString& t) {
    m_text = t;
    invalidateFilter();
  }

 protected:
  bool filterAcceptsRow(int row, const QModelIndex& parent) const override {
    QModelIndex i = sourceModel()->index(row, 0, parent);
    bool reviewed = i.data(ReviewedRole).toBool(), junk = i.data(JunkRole).toBool();
    qint64 cls = i.data(ClassIdRole).toLongLong();
    switch (m_filter) {
      case All: break;
      case Unreviewed: if (reviewed) return false; break;
      case Unlabelled: if (cls || junk) return false; break;
      case Labelled: if (!cls) return false; break;
      case Discarded: if (!junk) return false; break;
      case Small: if (i.data(SizeRole).toLongLong() > 3) return false; break;
    }
    if (m_classFilter && cls != m_classFilter) return false;
    if (!m_text.isEmpty()) {
      QString hay = i.data(Qt::DisplayRole).toString() + QLatin1Char(' ') + i.data(ClassNameRole).toString();
      if (!hay.contains(m_text, Qt::CaseInsensitive)) return false;
    }
    return true;
  }
  bool lessThan(const QModelIndex& a, const QModelIndex& b) const override {
    const Key ka = key(a), kb = key(b);
    qint64 sa = ka.size, sb = kb.size;
    qint64 ia = a.data(IdRole).toLongLong(), ib = b.data(IdRole).toLongLong();
    switch (m_sort) {
      case BySizeDesc: return sa != sb ? sa > sb : ia < ib;
      case BySizeAsc: return sa != sb ? sa < sb : ia < ib;
      case ById: return ia < ib;
      case ByClass: {
        const QString& ca = ka.className;
        const QString& cb = kb.className;
        return ca != cb ? ca < cb : sa > sb;
      }
      case UnreviewedFirst: {
        bool ra = ka.reviewed, rb = kb.reviewed;
        return ra != rb ? !ra : sa > sb;
      }
      case LeastCohesive: {
        double ca = m_scores.value(ia, 2.0), cb = m_scores.value(ib, 2.0);
        return ca != cb ? ca < cb : sa > sb;
      }
      case MostSimilar: {
        double ca = m_scores.value(ia, -2.0), cb = m_scores.value(ib, -2.0);
        return ca != cb ? ca > cb : sa > sb;
      }
    }
    return ia < ib;
  }

 private:
  struct Key {
    qint64 size = 0;
    QString className;
    bool reviewed = false;
    bool operator==(const Key& o) const { return size == o.size && className == o.className && reviewed == o.reviewed; }
  };
  static Key liveKey(const QModelIndex& i) {
    return {i.data(SizeRole).toLongLong(), i.data(ClassNameRole).toString(), i.data(ReviewedRole).toBool()};
  }
  Key key(const QModelIndex& i) const {
    auto it = m_frozen.constFind(i.data(IdRole).toLongLong());
    return it != m_frozen.constEnd() ? it.value() : liveKey(i);
  }
  // Whether two keys order alike under the current sort (a review does not matter to "Largest first").
  bool sameForSort(const Key& a, const Key& b) const {
    switch (m_sort) {
      case BySizeDesc:
      case BySizeAsc:
      case LeastCohesive:
      case MostSimilar: return a.size == b.size;
      case ById: return true;
      case ByClass: return a.className == b.className && a.size == b.size;
      case UnreviewedFirst: return a.reviewed == b.reviewed && a.size == b.size;
    }
    return a == b;
  }
  void freeze() {
    m_frozen.clear();
    if (!sourceModel()) return;
    for (int r = 0; r < sourceModel()->rowCount(); ++r) {
      const QModelIndex i = sourceModel()->index(r, 0);
      m_frozen.insert(i.data(IdRole).toLongLong(), liveKey(i));
    }
  }
  QHash<qint64, Key> m_frozen;
  Sort m_sort = BySizeDesc;
  Filter m_filter = All;
  QString m_text;
  QHash<qint64, double> m_scores;
  qint64 m_classFilter = 0;
};

}  // namespace reef::ui
