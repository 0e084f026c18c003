#include "ui/workbench.h"

#include <QSettings>

#include <QAbstractSpinBox>
#include <QAction>
#include <QApplication>
#include <QComboBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QEvent>
#include <QHBoxLayout>
#include <QHelpEvent>
#include <QInputDialog>
#include <QItemSelectionModel>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QListView>
#include <QListWidget>
#include <QMenu>
#include <QMessageBox>
#include <QColorDialog>
#include <QMouseEvent>
#include <QPainter>
#include <QPushButton>
#include <QPen>
#include <QSet>
#include <QSignalBlocker>
#include <QSortFilterProxyModel>
#include <QSplitter>
#include <QStackedWidget>
#include <QTextBrowser>
#include <QTimer>
#include <QUndoStack>
#include <QVBoxLayout>

#include <chrono>

#include "core/project/assist.h"
#include "core/project/cluster_service.h"
#include "core/project/curation.h"
#include "core/project/frames.h"
#include "core/project/project.h"
#include "core/project/queries.h"
#include "ui/cluster_models.h"
#include "ui/cluster_proxy_model.h"
#include "ui/delegates.h"
#include "ui/edit_command.h"
#include "ui/project_session.h"
#include "ui/thumbnail_loader.h"

namespace reef::ui {


namespace {

const char* const kPalette[] = {"#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6",
                                "#bfef45", "#fabed4", "#469990", "#dcbeff", "#9a6324", "#800000", "#000075"};


}  // namespace

Workbench::~Workbench() { unload(); }

QSortFilterProxyModel* Workbench::clusterProxy() const { return m_proxy; }

QUndoStack* Workbench::undoStack() const { return m_session->curationUndo(); }

Project* Workbench::project() const { return m_session->project(); }

bool Workbench::loadClustering() {
  unload();
  Project* p = project();
  if (!p) return false;
  try {
    m_curation = std::make_unique<Curation>(*p);
  } catch (const std::exception& e) {
    m_curation.reset();
    m_lastError = QString::fromUtf8(e.what());
    m_placeholder->setText(tr("<h3>No clustering to curate</h3><p>%1</p>").arg(m_lastError.toHtmlEscaped()));
    m_stack->setCurrentWidget(m_placeholder);
    return false;
  }
  m_thumbs->setProject(m_session->path());
  m_sequences->setProject(p);
  m_sequences->setOrderer([this](const std::vector<std::int64_t>& ids) {
    return m_curation ? orderByAtypicality(*project(), *m_curation, ids) : ids;
  });
  resync();
  m_stack->setCurrentIndex(1);
  if (m_proxy->rowCount() > 0) m_clusterView->setCurrentIndex(m_proxy->index(0, 0));
  return true;
}

Assistant* Workbench::assistant() {
  if (!m_assistant && !m_assistantTried && project() && m_curation) {
    m_assistantTried = true;
    try {
      ReadTransaction snapshot(project()->db());
      m_assistant = std::make_unique<Assistant>(*project(), *m_curation);
      m_assistantError.clear();
    } catch (const std::exception& e) {
      m_assistant.reset();
      m_assistantError = QString::fromUtf8(e.what());
    }
  }
  return m_assistant.get();
}

void Workbench::unload() {
  if (m_curation) m_session->curationUndo()->clear();
  m_clusters->load(nullptr, nullptr);
  m_sequences->setProject(nullptr);
  m_thumbs->setProject(QString());
  m_assistant.reset();
  m_assistantTried = false;
  m_curation.reset();
  m_candidate = {0, 0};
  if (m_stack) m_stack->setCurrentWidget(m_placeholder);
}

void Workbench::resync() {
  if (!m_curation) return;
  m_resyncQueued = false;
  auto selected = selectedClusters();
  m_replaying = true;
  QUndoStack* undo = m_session->curationUndo();
  undo->clear();
  int done = 0;
  try {
    for (const auto& e : m_curation->history()) {
      if (e.state == 2) continue;
      undo->push(new EditCommand(this, QString::fromStdString(e.summary)));
      if (e.state == 0) ++done;
    }
    undo->setIndex(done);
  } catch (const std::exception& e) {
    m_lastError = QString::fromUtf8(e.what());
  }
  undo->setClean();
  m_replaying = false;
  ReadTransaction snapshot(project()->db());
  m_clusters->load(project(), m_curation.get());
  // The assistant (every member's embedding: seconds for a million sequences) is loaded when the
  // merge queue, a suggestion or the similarity sort first needs it (assistant()).
  m_assistant.reset();
  m_assistantTried = false;
  rebuildClassList();
  QVector<qint64> keep;
  for (auto id : selected) keep << id;
  selectClusters(keep);
  onClusterSelectionChanged();
  updateProgress();
}

void Workbench::rebuildClassList() {
  m_classList->clear();
  {
    // The filter box: the fixed filters, then one entry per class.
    QSignalBlocker block(m_filter);
    int current = m_filter->currentIndex();
    while (m_filter->count() > ClusterProxyModel::kFixedFilters) m_filter->removeItem(ClusterProxyModel::kFixedFilters);
    if (m_curation)
      for (const auto& c : m_curation->classes())
        m_filter->addItem(tr("Class: %1").arg(QString::fromStdString(c.name)), QVariant::fromValue<qint64>(c.id));
    m_filter->setCurrentIndex(current < m_filter->count() ? current : 0);
  }
  if (!m_curation) return;
  int i = 1;
  for (const auto& c : m_curation->classes()) {
    QPixmap swatch(14, 14);
    swatch.fill(QColor(QString::fromStdString(c.color)));
    QString key = i <= 9 ? QStringLiteral("%1  ").arg(i) : QStringLiteral("   ");
    auto* item = new QListWidgetItem(QIcon(swatch), key + QString::fromStdString(c.name), m_classList);
    item->setData(Qt::UserRole, QVariant::fromValue<qint64>(c.id));
    ++i;
  }
}

std::vector<std::int64_t> Workbench::selectedClusters() const {
  std::vector<std::int64_t> ids;
  QModelIndexList rows = m_clusterView->selectionModel()->selectedIndexes();
  std::sort(rows.begin(), rows.end(), [](const QModelIndex& a, const QModelIndex& b) { return a.row() < b.row(); });
  // The current (focused) cluster first: it is the merge target.
  QModelIndex current = m_clusterView->currentIndex();
  if (current.isValid() && m_clusterView->selectionModel()->isSelected(current))
    ids.push_back(current.data(IdRole).toLongLong());
  for (const auto& i : rows) {
    std::int64_t id = i.data(IdRole).toLongLong();
    if (std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
  }
  return ids;
}

QVector<qint64> Workbench::selectedSequences() const {
  QVector<qint64> ids;
  for (const auto& i : m_sequenceView->selectionModel()->selectedIndexes()) ids << i.data(IdRole).toLongLong();
  return ids;
}

void Workbench::selectClusters(const QVector<qint64>& ids) {
  QItemSelection sel;
  QModelIndex first;
  for (auto id : ids) {
    int row = m_clusters->rowOf(id);
    if (row < 0) continue;
    QModelIndex p = m_proxy->mapFromSource(m_clusters->index(row));
    if (!p.isValid()) continue;
    if (!first.isValid()) first = p;
    sel.select(p, p);
  }
  // The current index goes through the view, so that Shift+arrow extends from here (the view's
  // selection anchor); with the selection mode off for that call it changes no selection, and the
  // one select() below is the only selection change (the sequence pane reloads once).
  if (first.isValid()) {
    const auto mode = m_clusterView->selectionMode();
    m_clusterView->setSelectionMode(QAbstractItemView::NoSelection);
    m_clusterView->setCurrentIndex(first);
    m_clusterView->setSelectionMode(mode);
  }
  m_clusterView->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
  if (first.isValid()) m_clusterView->scrollTo(first);
}

void Workbench::onClusterSelectionChanged() {
  if (!m_curation) return;
  ReadTransaction snapshot(project()->db());
  m_sequences->showClusters(selectedClusters());
}

void Workbench::setSortMode(int mode) {
  auto sort = static_cast<ClusterProxyModel::Sort>(mode);
  if (m_sort->currentIndex() != mode) m_sort->setCurrentIndex(mode);
  if (sort == ClusterProxyModel::LeastCohesive && m_curation) {
    QHash<qint64, double> scores;
    try {
      for (auto& [id, c] : clusterCohesion(*project(), *m_curation)) scores.insert(id, c);
    } catch (const std::exception& e) {
      Q_EMIT statusMessage(QString::fromUtf8(e.what()));
    }
    m_proxy->setScores(scores);
  } else if (sort == ClusterProxyModel::MostSimilar) {
    QHash<qint64, double> scores;
    auto sel = selectedClusters();
    if (!sel.empty() && assistant()) {
      for (int r = 0; r < m_clusters->rowCount(); ++r) {
        qint64 id = m_clusters->idAt(r);
        try {
          scores.insert(id, id == sel[0] ? 2.0 : m_assistant->similarity(sel[0], id));
        } catch (const std::exception&) {
        }
      }
    } else {
      Q_EMIT statusMessage(assistant() ? tr("Select a cluster to compare with.") : tr("Similarity needs embeddings."));
    }
    m_proxy->setScores(scores);
  }
  m_proxy->setSort(sort);
  // Remembered for the next window: the sorts that need nothing else (not the two computed from a
  // selection or the embeddings at the moment they were chosen).
  if (sort < ClusterProxyModel::LeastCohesive) QSettings().setValue(QStringLiteral("workbench/sort"), mode);
  auto sel = selectedClusters();
  if (!sel.empty()) {
    QModelIndex i = m_proxy->mapFromSource(m_clusters->index(m_clusters->rowOf(sel[0])));
    if (i.isValid()) m_clusterView->scrollTo(i);
  }
}

bool Workbench::showFrameOfSelection() {
  if (!project()) return false;
  qint64 patch = 0;
  QModelIndex cur = m_sequenceView->currentIndex();
  if (!cur.isValid() && m_sequences->rowCount() > 0) cur = m_sequences->index(0);
  if (!cur.isValid()) return refuse(tr("Select a cluster or a sequence first."));
  QVariantList patches = cur.data(PatchIdsRole).toList();
  if (patches.isEmpty()) return false;
  patch = patches.first().toLongLong();
  try {
    PatchLocation loc = locatePatch(*project(), patch);
    cv::Mat frame = readSourceFrame(loc.sourcePath, loc.sourceKind, loc.frameIndex);
    QImage img(frame.data, frame.cols, frame.rows, static_cast<int>(frame.step), QImage::Format_BGR888);
    QImage shown = img.copy();
    {
      QPainter p(&shown);
      p.setPen(QPen(QColor(255, 220, 0), std::max(2, frame.cols / 400)));
      p.drawRect(loc.box.x, loc.box.y, loc.box.width, loc.box.height);
    }
    auto* dlg = new QDialog(this);
    dlg->setAttribute(Qt::WA_DeleteOnClose);
    dlg->setObjectName(QStringLiteral("frameDialog"));
    dlg->setWindowTitle(tr("%1 — frame %2").arg(QString::fromStdString(loc.sourcePath)).arg(loc.frameIndex));
    auto* layout = new QVBoxLayout(dlg);
    auto* label = new QLabel(dlg);
    label->setPixmap(QPixmap::fromImage(shown.scaled(960, 720, Qt::KeepAspectRatio, Qt::SmoothTransformation)));
    layout->addWidget(label);
    layout->addWidget(new QLabel(tr("Sequence %1, patch box %2,%3 %4x%5 (source pixels)")
                                     .arg(loc.sequenceId).arg(loc.box.x).arg(loc.box.y).arg(loc.box.width).arg(loc.box.height), dlg));
    dlg->open();
    m_lastFrameShown = shown;
  } catch (const std::exception& e) {
    return refuse(QString::fromUtf8(e.what()));
  }
  return true;
}

void Workbench::applyResult(const EditResult& result, Applied how, const QString& text) {
  ReadTransaction snapshot(project()->db());  // every re-read below under one shared lock
  if (m_assistant && result.membersChanged) m_assistant->update(result);  // classes are read at query time
  m_clusters->apply(result);
  m_sequences->apply(result);
  if (result.classesChanged) rebuildClassList();
  auto shown = [this](const std::vector<std::int64_t>& ids) {
    QVector<qint64> in;
    for (auto id : ids) {
      const int row = m_clusters->rowOf(id);
      if (row >= 0 && m_proxy->mapFromSource(m_clusters->index(row)).isValid()) in << id;
    }
    return in;
  };
  auto names = [](const QVector<qint64>& ids) {
    QStringList s;
    for (auto id : ids) s << QStringLiteral("#%1").arg(id);
    return s.join(QStringLiteral(", "));
  };
  if (how != Applied::Edit) {
    // Undo / redo: select and show what changed, so that the person sees what came back.
    std::vector<std::int64_t> touched = result.changedClusters;
    touched.insert(touched.end(), result.addedClusters.begin(), result.addedClusters.end());
    const QVector<qint64> sel = shown(touched);
    if (!sel.isEmpty()) selectClusters(sel);
    const QString verb = how == Applied::Undo ? tr("Undone") : tr("Redone");
    Q_EMIT statusMessage(sel.isEmpty() ? tr("%1: %2").arg(verb, text)
                                       : tr("%1: %2 (cluster %3 selected)").arg(verb, text, names(sel)));
  } else if (!result.addedClusters.empty()) {
    // New clusters of a split or move get selected together with the target, and named.
    QVector<qint64> sel;
    for (auto id : result.changedClusters) sel << id;
    for (auto id : result.addedClusters) sel << id;
    selectClusters(sel);
    QVector<qint64> added;
    for (auto id : result.addedClusters) added << id;
    Q_EMIT statusMessage(tr("%1: new cluster %2, selected with %3").arg(m_pendingText.isEmpty() ? tr("Done") : m_pendingText,
                                                                         names(added), names(shown(result.changedClusters))));
  } else {
    // Any other edit (a merge, a class, junk, reviewed) says what it did, so that the line above the
    // grid never goes on showing an earlier edit's or an undo's message.
    if (!m_pendingText.isEmpty()) Q_EMIT statusMessage(tr("%1: done (Ctrl+Z undoes it).").arg(m_pendingText));
  }
  if (how == Applied::Edit && result.addedClusters.empty() && m_anchorRow >= 0 && selectedClusters().empty() &&
      m_proxy->rowCount() > 0) {
    // The edit took the selection out of the view (a filter such as "Not reviewed" or "Without
    // class"): the cluster now at its place, the next one still in the view, becomes the selection.
    const QModelIndex next = m_proxy->index(std::min(m_anchorRow, m_proxy->rowCount() - 1), 0);
    m_clusterView->setCurrentIndex(next);  // current, selected and the anchor of Shift+arrow
    m_clusterView->scrollTo(next);
  }
  m_anchorRow = -1;
  // The merge queue's pair goes stale when an undo / redo changed the clusters, or when an edit
  // removed one of the two: say so rather than offer a pair that is no longer the nearest or gone.
  if (m_candidate.first) {
    const bool gone = std::find(result.removedClusters.begin(), result.removedClusters.end(), m_candidate.first) !=
                          result.removedClusters.end() ||
                      std::find(result.removedClusters.begin(), result.removedClusters.end(), m_candidate.second) !=
                          result.removedClusters.end();
    if (how != Applied::Edit || gone) {
      m_candidate = {0, 0};
      m_candidateLabel->setText(how != Applied::Edit
                                    ? tr("Merge queue: the clusters changed (%1). Press Q for the nearest pair now.")
                                          .arg(how == Applied::Undo ? tr("undo") : tr("redo"))
                                    : tr("Merge queue: the pair was edited away. Press Q for the nearest pair now."));
    }
  } else if (how != Applied::Edit && m_candidateLabel->text().contains(QStringLiteral("look alike"))) {
    m_candidateLabel->setText(tr("Merge queue: the clusters changed. Press Q for the nearest pair now."));
  }
  updateProgress();
}

void Workbench::reportError(const QString& what, const QString& message) {
  m_lastError = message;
  Q_EMIT errorOccurred(tr("%1 failed: %2").arg(what, message));
  // The stack may have moved without the project: rebuild both from the journal.
  if (!m_resyncQueued) {
    m_resyncQueued = true;
    // Another program's commit reloads every view (the session's signal); else this one alone.
    QTimer::singleShot(0, this, [this] {
      if (!m_session->checkNow()) reloadFromProject();
    });
  }
}

bool Workbench::push(const QString& text, std::function<EditResult(Curation&)> edit) {
  if (refuseIfChangedElsewhere(text)) return false;
  m_lastError.clear();
  m_anchorRow = -1;
  for (const QModelIndex& i : m_clusterView->selectionModel()->selectedIndexes())
    if (m_anchorRow < 0 || i.row() < m_anchorRow) m_anchorRow = i.row();
  m_pendingText = text;
  auto* cmd = new EditCommand(this, text, std::move(edit));
  m_session->curationUndo()->push(cmd);  // runs redo(); an obsolete (failed or empty) command is dropped by the stack
  return m_lastError.isEmpty();
}

bool Workbench::refuseIfChangedElsewhere(const QString& what) {
  if (!changedElsewhere()) return false;
  m_session->checkNow();  // every view reloads, this one through onChangedExternally
  m_lastError = tr("%1 was not applied: the project was changed by %2, and this view "
                   "was reloaded to show it. Check the clusters and repeat the edit if it still applies.")
                    .arg(what, m_session->changedBy());
  Q_EMIT errorOccurred(m_lastError);
  return true;
}

bool Workbench::changedElsewhere() { return m_curation && !m_replaying && m_session->changedElsewhere(); }

QString Workbench::changedBy() const { return m_session->changedBy(); }

void Workbench::reloadFromProject() {
  if (!m_curation) return;
  std::int64_t current = 0;
  try {
    current = currentClusteringId(*project());
  } catch (const std::exception&) {
    resync();
    return;
  }
  if (current != m_curation->clusteringId()) {
    // Re-clustered elsewhere: show the new current clustering (the old one keeps its edits).
    loadClustering();
    QString who = m_session->changedBy();
    if (!who.isEmpty()) who[0] = who[0].toUpper();
    Q_EMIT statusMessage(tr("%1 made a new clustering current; it is shown now.").arg(who));
    return;
  }
  resync();
}

void Workbench::onChangedExternally() {
  if (!m_curation) {
    loadClustering();  // a job or the CLI may have made the first clustering
    return;
  }
  if (m_replaying) {  // inside the undo stack's replay: reload once it is done
    QTimer::singleShot(0, this, [this] { onChangedExternally(); });
    return;
  }
  const std::int64_t before = m_curation->clusteringId();
  reloadFromProject();  // says so itself when another clustering became current
  if (!m_curation) return;
  if (m_curation->clusteringId() != before) {
    m_newClusteringSaid.start();
  } else if (!m_newClusteringSaid.isValid() || m_newClusteringSaid.elapsed() > 5000) {
    // (A write that follows a re-clustering, e.g. a checkpoint, must not hide that message.)
    Q_EMIT statusMessage(tr("The project was changed by %1; the view was reloaded.").arg(m_session->changedBy()));
  }
}

SessionProgress Workbench::progress() const {
  SessionProgress p;
  if (!m_curation) return p;
  for (int r = 0; r < m_clusters->rowCount(); ++r) {
    const ClusterRow& c = m_clusters->clusterAt(r);
    ++p.clusters;
    p.sequences += c.size;
    if (c.reviewed) ++p.reviewed;
    if (c.junk) ++p.junk;
    if (c.classId) p.covered += c.size;
  }
  p.classes = static_cast<int>(m_classList->count());
  p.secondsSpent = m_session->secondsSpent();
  return p;
}

void Workbench::updateProgress() {
  SessionProgress p = progress();
  qint64 m = p.secondsSpent / 60;
  QString text = tr("%1 clusters, %2 reviewed · %3 of %4 sequences in classes (%5%) · %6 classes · %7 h %8 min")
                     .arg(p.clusters)
                     .arg(p.reviewed)
                     .arg(p.covered)
                     .arg(p.sequences)
                     .arg(p.sequences ? 100 * p.covered / p.sequences : 0)
                     .arg(p.classes)
                     .arg(m / 60)
                     .arg(m % 60, 2, 10, QLatin1Char('0'));
  // The count follows the filter: say how many the view shows when it hides some.
  const int shown = m_proxy->rowCount();
  if (shown != p.clusters) text = tr("%1 of %2 clusters shown · ").arg(shown).arg(p.clusters) + text;
  // The order is kept while the person edits; say when a re-sort would move tiles.
  if (m_proxy->orderIsStale()) text += tr(" · order kept, F5 re-sorts");
  m_progressLabel->setText(text);
  Q_EMIT progressChanged(text);
}

// --- edits -----------------------------------------------------------------------------------

bool Workbench::refuse(const QString& why) {
  m_lastError = why;
  Q_EMIT statusMessage(why);
  return false;
}

bool Workbench::mergeSelected() {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.size() < 2) return refuse(tr("Select two or more clusters to merge (Ctrl+click, Shift+click)."));
  return push(tr("Merge %1 clusters").arg(ids.size()), [ids](Curation& c) { return c.merge(ids); });
}

bool Workbench::splitSelected(int k, bool preview) {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.size() != 1) return refuse(tr("Select exactly one cluster to split."));
  std::vector<std::vector<std::int64_t>> groups;
  try {
    groups = proposeSplit(*project(), *m_curation, ids[0], k);
  } catch (const std::exception& e) {
    return refuse(QString::fromUtf8(e.what()));
  }
  if (preview && !confirmSplit(groups)) return false;
  std::int64_t cluster = ids[0];
  return push(tr("Split cluster into %1").arg(groups.size()), [cluster, groups](Curation& c) { return c.split(cluster, groups); });
}

bool Workbench::moveSelectedSequencesToNewCluster() {
  QVector<qint64> seqs = selectedSequences();
  if (seqs.isEmpty()) return refuse(tr("Select sequences in the right-hand view first."));
  return moveSequences(seqs, 0);
}

bool Workbench::moveSequences(const QVector<qint64>& seqs, qint64 cluster) {
  if (!m_curation || seqs.isEmpty()) return false;
  std::vector<std::int64_t> ids(seqs.begin(), seqs.end());
  const QString what = seqs.size() == 1 ? tr("Move 1 sequence") : tr("Move %1 sequences").arg(seqs.size());
  if (!cluster) return push(tr("%1 to a new cluster").arg(what), [ids](Curation& c) { return c.moveSequences(ids, 0); });
  // A drop changes nothing else on screen the person would notice at once: applyResult says what it did.
  return push(tr("%1 to #%2").arg(what).arg(cluster), [ids, cluster](Curation& c) { return c.moveSequences(ids, cluster); });
}

bool Workbench::assignSelected(int classIndex) {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.empty()) return refuse(tr("Select clusters first."));
  std::int64_t classId = 0;
  if (classIndex >= 0) {
    if (classIndex >= m_classList->count())
      return refuse(tr("There is no class %1 yet: create one with C.").arg(classIndex + 1));
    classId = m_classList->item(classIndex)->data(Qt::UserRole).toLongLong();
  }
  QString name = classIndex >= 0 ? m_classList->item(classIndex)->text().mid(3) : tr("no class");
  return push(tr("Assign %1 clusters to %2").arg(ids.size()).arg(name), [ids, classId](Curation& c) { return c.assignClass(ids, classId); });
}

bool Workbench::toggleReviewedSelected() {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.empty()) return refuse(tr("Select clusters first."));
  bool all = true;
  for (auto id : ids) all &= m_clusters->clusterAt(m_clusters->rowOf(id)).reviewed;
  return push(all ? tr("Mark not reviewed") : tr("Mark reviewed"), [ids, all](Curation& c) { return c.setReviewed(ids, !all); });
}

bool Workbench::toggleJunkSelected() {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.empty()) return refuse(tr("Select clusters first."));
  bool all = true;
  for (auto id : ids) all &= m_clusters->clusterAt(m_clusters->rowOf(id)).junk;
  return push(all ? tr("Restore %1 clusters").arg(ids.size()) : tr("Discard %1 clusters").arg(ids.size()),
       [ids, all](Curation& c) { return c.setJunk(ids, !all); });
}

bool Workbench::renameSelected(const QString& name) {
  auto ids = selectedClusters();
  if (!m_curation || ids.size() != 1) return refuse(tr("Select one cluster to rename."));
  std::int64_t id = ids[0];
  std::string n = name.toStdString();
  return push(tr("Rename cluster"), [id, n](Curation& c) { return c.renameCluster(id, n); });
}

bool Workbench::markSelectedNotSame() {
  auto ids = selectedClusters();
  if (!m_curation || ids.size() != 2) return refuse(tr("Select exactly two clusters."));
  if (!push(tr("Mark not the same"), [ids](Curation& c) { return c.link(ids[0], ids[1], "not_same"); })) return false;
  Q_EMIT statusMessage(tr("Clusters #%1 and #%2 marked as not the same: the merge queue will not propose them together.")
                           .arg(ids[0])
                           .arg(ids[1]));
  return true;
}

bool Workbench::createClass(const QString& name, const QString& color) {
  if (!m_curation) return false;
  QString col = color;
  if (col.isEmpty()) col = QString::fromLatin1(kPalette[static_cast<size_t>(m_classList->count()) % (sizeof kPalette / sizeof *kPalette)]);
  std::string n = name.toStdString(), c = col.toStdString();
  m_lastError.clear();
  return push(tr("Create class %1").arg(name), [n, c](Curation& cur) { return cur.createClass(n, c); });
}

bool Workbench::renameClass(qint64 classId, const QString& name) {
  if (!m_curation) return false;
  std::string n = name.toStdString();
  m_lastError.clear();
  return push(tr("Rename class"), [classId, n](Curation& c) { return c.renameClass(classId, n); });
}

bool Workbench::recolorClass(qint64 classId, const QString& color) {
  if (!m_curation) return false;
  std::string c = color.toStdString();
  m_lastError.clear();
  return push(tr("Recolour class"), [classId, c](Curation& cur) { return cur.recolorClass(classId, c); });
}

bool Workbench::deleteClass(qint64 classId) {
  if (!m_curation) return false;
  m_lastError.clear();
  return push(tr("Delete class"), [classId](Curation& c) { return c.deleteClass(classId); });
}

bool Workbench::selectNextUnreviewed() {
  int rows = m_proxy->rowCount();
  if (rows == 0) return false;
  int start = m_clusterView->currentIndex().isValid() ? m_clusterView->currentIndex().row() : -1;
  for (int step = 1; step <= rows; ++step) {
    int r = (start + step) % rows;
    QModelIndex i = m_proxy->index(r, 0);
    if (!i.data(ReviewedRole).toBool() && !i.data(JunkRole).toBool()) {
      m_clusterView->setCurrentIndex(i);  // current, selected and the anchor of Shift+arrow
      m_clusterView->scrollTo(i);
      return true;
    }
  }
  Q_EMIT statusMessage(tr("Every cluster is reviewed."));
  return false;
}

bool Workbench::nextCandidate() {
  if (!m_curation) return false;
  if (!assistant()) return refuse(tr("The merge queue needs embeddings: %1").arg(m_assistantError));
  try {
    auto c = m_assistant->mergeCandidates(1);
    if (c.empty()) {
      m_candidate = {0, 0};
      m_candidateLabel->setText(tr("Merge queue: no candidate pair left."));
      return false;
    }
    m_candidate = {c[0].a, c[0].b};
  } catch (const std::exception& e) {
    return refuse(QString::fromUtf8(e.what()));
  }
  selectClusters({m_candidate.first, m_candidate.second});
  m_candidateLabel->setText(tr("Merge queue: clusters %1 and %2 look alike. A merges, D rejects, Q skips.")
                                .arg(m_candidate.first)
                                .arg(m_candidate.second));
  return true;
}

bool Workbench::acceptCandidate() {
  if (!m_candidate.first) return refuse(tr("Press Q for a candidate pair first."));
  std::vector<std::int64_t> ids{m_candidate.first, m_candidate.second};
  m_candidate = {0, 0};
  const bool ok = push(tr("Merge suggested pair"), [ids](Curation& c) { return c.merge(ids); });
  nextCandidate();
  return ok;
}

bool Workbench::rejectCandidate() {
  if (!m_candidate.first) return refuse(tr("Press Q for a candidate pair first."));
  auto pair = m_candidate;
  m_candidate = {0, 0};
  const bool ok = push(tr("Reject suggested pair"), [pair](Curation& c) { return c.link(pair.first, pair.second, "rejected"); });
  nextCandidate();
  return ok;
}

QVector<QPair<qint64, qint64>> Workbench::suggestionPage(int pageSize, QSet<qint64>* noFit, QHash<qint64, QString>* why) {
  QVector<QPair<qint64, qint64>> page;
  if (!assistant()) {
    refuse(tr("Class suggestions need embeddings: %1").arg(m_assistantError));
    return page;
  }
  try {
    for (const auto& s : m_assistant->classSuggestions()) {
      if (page.size() >= pageSize) break;
      page << qMakePair<qint64, qint64>(s.cluster, s.classId);
      if (noFit && !s.fits) noFit->insert(s.cluster);
      if (why && !s.fits)
        why->insert(s.cluster, s.fitBarFromSpread
                                   ? tr("Its cosine to the class is %1, below %2: the least typical of your labelled "
                                        "clusters is that like its own class.")
                                         .arg(s.similarity, 0, 'f', 3)
                                         .arg(s.fitBar, 0, 'f', 3)
                                   : tr("Its cosine to the class is %1, below %2: how alike your two most alike classes "
                                        "are.")
                                         .arg(s.similarity, 0, 'f', 3)
                                         .arg(s.fitBar, 0, 'f', 3));
    }
  } catch (const std::exception& e) {
    refuse(QString::fromUtf8(e.what()));
  }
  if (page.isEmpty() && m_lastError.isEmpty()) Q_EMIT statusMessage(tr("No suggestions: label a few clusters first."));
  return page;
}

bool Workbench::useSelectionAsExemplar(bool negative, bool allPatches) {
  QVector<qint64> seqs;
  // In view order (most atypical first), so ranks follow what the user sees.
  QModelIndexList rows = m_sequenceView->selectionModel()->selectedIndexes();
  std::sort(rows.begin(), rows.end(), [](const QModelIndex& a, const QModelIndex& b) { return a.row() < b.row(); });
  for (const auto& i : rows) seqs << i.data(IdRole).toLongLong();
  if (seqs.isEmpty()) return refuse(tr("Select sequences in the right-hand view first."));
  Q_EMIT exemplarsRequested(seqs, negative, allPatches);
  return true;
}

bool Workbench::confirmSuggestions(const QVector<QPair<qint64, qint64>>& page) {
  if (!m_curation || page.isEmpty()) return false;
  if (refuseIfChangedElsewhere(tr("Confirm %1 suggested classes").arg(page.size()))) return false;
  // One edit (Curation::assignClasses): one undo step now and in the journal, so after a reload
  // one undo still takes back the whole page.
  std::vector<std::pair<std::vector<std::int64_t>, std::int64_t>> groups;
  for (const auto& p : page) {
    auto it = std::find_if(groups.begin(), groups.end(), [&](const auto& g) { return g.second == p.second; });
    if (it == groups.end()) groups.push_back({{p.first}, p.second});
    else it->first.push_back(p.first);
  }
  push(tr("Confirm %1 suggested classes").arg(page.size()), [groups](Curation& c) { return c.assignClasses(groups); });
  return true;
}

}  // namespace reef::ui
