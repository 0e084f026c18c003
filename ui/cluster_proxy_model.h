#pragma once
// The workbench's cluster overview order and filter: a QSortFilterProxyModel over ClusterListModel.

#include <QHash>
#include <QSortFilterProxyModel>
#include <QString>

#include "ui/cluster_models.h"

namespace reef::ui {

// Sorting and filtering of the cluster overview (by size, id, class, reviewed; text search on
// name and class).
class ClusterProxyModel : public QSortFilterProxyModel {
 public:
  enum Sort { BySizeDesc, BySizeAsc, ById, ByClass, UnreviewedFirst, LeastCohesive, MostSimilar };
  enum Filter { All, Unreviewed, Unlabelled, Labelled, Discarded, Small };
  static constexpr int kFixedFilters = Small + 1;  // the filter box's entries before the per-class ones
  using QSortFilterProxyModel::QSortFilterProxyModel;

  void setSort(Sort s) {
    m_sort = s;
    invalidate();
    sort(0);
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
    qint64 sa = a.data(SizeRole).toLongLong(), sb = b.data(SizeRole).toLongLong();
    qint64 ia = a.data(IdRole).toLongLong(), ib = b.data(IdRole).toLongLong();
    switch (m_sort) {
      case BySizeDesc: return sa != sb ? sa > sb : ia < ib;
      case BySizeAsc: return sa != sb ? sa < sb : ia < ib;
      case ById: return ia < ib;
      case ByClass: {
        QString ca = a.data(ClassNameRole).toString(), cb = b.data(ClassNameRole).toString();
        return ca != cb ? ca < cb : sa > sb;
      }
      case UnreviewedFirst: {
        bool ra = a.data(ReviewedRole).toBool(), rb = b.data(ReviewedRole).toBool();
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
  Sort m_sort = BySizeDesc;
  Filter m_filter = All;
  QString m_text;
  QHash<qint64, double> m_scores;
  qint64 m_classFilter = 0;
};

}  // namespace reef::ui
