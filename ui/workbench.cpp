#include "ui/workbench.h"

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
#include "core/store/database.h"
#include "ui/cluster_models.h"
#include "ui/delegates.h"
#include "ui/edit_command.h"
#include "ui/thumbnail_loader.h"

namespace reef::ui {

// Sorting and filtering of the cluster overview (by size, id, class, reviewed; text search on
// name and class).
class ClusterProxyModel : public QSortFilterProxyModel {
 public:
  enum Sort { BySizeDesc, BySizeAsc, ById, ByClass, UnreviewedFirst, LeastCohesive, MostSimilar };
  enum Filter { All, Unreviewed, Unlabelled, Labelled, Discarded, Small };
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

namespace {

constexpr int kFixedFilters = 6;  // the entries of the filter box before the per-class ones

bool refuse(Workbench* w, QString& lastError, const QString& why) {
  lastError = why;
  Q_EMIT w->statusMessage(why);
  return false;
}

const char* const kPalette[] = {"#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6",
                                "#bfef45", "#fabed4", "#469990", "#dcbeff", "#9a6324", "#800000", "#000075"};

QListView* makeIconView(QWidget* parent) {
  auto* v = new QListView(parent);
  v->setViewMode(QListView::IconMode);
  v->setResizeMode(QListView::Adjust);
  v->setMovement(QListView::Static);
  v->setUniformItemSizes(true);
  v->setSelectionMode(QAbstractItemView::ExtendedSelection);
  v->setSpacing(4);
  v->setMouseTracking(true);
  v->setLayoutMode(QListView::Batched);
  v->setBatchSize(200);
  return v;
}

}  // namespace

Workbench::Workbench(QWidget* parent) : QWidget(parent) {
  m_undo = new QUndoStack(this);
  m_thumbs = new ThumbnailLoader(this);
  m_clusters = new ClusterListModel(this);
  m_proxy = new ClusterProxyModel(this);
  m_proxy->setSourceModel(m_clusters);
  m_proxy->setDynamicSortFilter(true);
  m_proxy->sort(0);
  m_sequences = new SequenceListModel(this);

  m_stack = new QStackedWidget(this);
  m_placeholder = new QLabel(this);
  m_placeholder->setAlignment(Qt::AlignCenter);
  m_placeholder->setWordWrap(true);
  m_placeholder->setText(tr("<h3>No clustering yet</h3><p>Track sources, embed and cluster them "
                            "(reefsearch embed, reefsearch cluster) to start merging.</p>"));

  auto* page = new QWidget(this);
  // Toolbar row: search, filter, sort, progress.
  m_search = new QLineEdit(page);
  m_search->setPlaceholderText(tr("Search clusters and classes (Ctrl+F)"));
  m_search->setClearButtonEnabled(true);
  m_filter = new QComboBox(page);
  m_filter->setObjectName(QStringLiteral("clusterFilter"));
  m_filter->addItems({tr("All clusters"), tr("Not reviewed"), tr("Without class"), tr("With class"), tr("Discarded"),
                      tr("Small (<= 3)")});
  m_sort = new QComboBox(page);
  m_sort->setObjectName(QStringLiteral("clusterSort"));
  m_sort->addItems({tr("Largest first"), tr("Smallest first"), tr("By id"), tr("By class"), tr("Not reviewed first"),
                    tr("Least cohesive first"), tr("Most similar to the selected")});
  m_progressLabel = new QLabel(page);
  m_progressLabel->setObjectName(QStringLiteral("sessionProgress"));
  auto* bar = new QHBoxLayout;
  m_search->setMinimumWidth(220);
  bar->addWidget(m_search, 2);
  bar->addWidget(m_filter);
  bar->addWidget(m_sort);
  bar->addWidget(m_progressLabel, 3);

  m_clusterView = makeIconView(page);
  m_clusterView->setObjectName(QStringLiteral("clusterView"));
  m_clusterView->setModel(m_proxy);
  m_clusterView->setItemDelegate(new ClusterDelegate(m_thumbs, this));
  m_clusterView->setGridSize(ClusterDelegate::tileSize() + QSize(6, 6));
  m_clusterView->setAcceptDrops(true);
  m_clusterView->setDropIndicatorShown(true);
  m_clusterView->setDragDropMode(QAbstractItemView::DropOnly);

  m_sequenceView = makeIconView(page);
  m_sequenceView->setObjectName(QStringLiteral("sequenceView"));
  m_sequenceView->setModel(m_sequences);
  m_sequenceDelegate = new SequenceDelegate(m_thumbs, this);
  m_sequenceView->setItemDelegate(m_sequenceDelegate);
  m_sequenceView->setDragEnabled(true);
  m_sequenceView->setDragDropMode(QAbstractItemView::DragOnly);
  m_sequenceView->setDefaultDropAction(Qt::MoveAction);
  m_sequenceView->setContextMenuPolicy(Qt::CustomContextMenu);
  connect(m_sequenceView, &QWidget::customContextMenuRequested, this, [this](const QPoint& pos) {
    const QModelIndex at = m_sequenceView->indexAt(pos);
    if (!at.isValid()) return;
    QMenu menu(this);
    for (const char* id : {"exemplar", "exemplar_negative", "exemplar_all"})
      if (QAction* a = action(QString::fromLatin1(id))) menu.addAction(a);
    QMenu* one = menu.addMenu(tr("Use one patch as exemplar"));
    const QVariantList patches = at.data(PatchIdsRole).toList();
    for (int i = 0; i < patches.size(); ++i) {
      const qint64 patch = patches[i].toLongLong();
      QImage thumb = m_thumbs->patch(patch);
      one->addAction(thumb.isNull() ? QIcon() : QIcon(QPixmap::fromImage(thumb)), tr("Patch %1 of %2").arg(i + 1).arg(patches.size()),
                     this, [this, patch] { Q_EMIT patchExemplarRequested(patch, false); });
    }
    menu.addSeparator();
    for (const char* id : {"frame", "move_new"})
      if (QAction* a = action(QString::fromLatin1(id))) menu.addAction(a);
    menu.exec(m_sequenceView->viewport()->mapToGlobal(pos));
  });

  m_classList = new QListWidget(page);
  m_classList->setObjectName(QStringLiteral("classList"));
  m_classList->setMaximumWidth(220);
  m_candidateLabel = new QLabel(page);
  m_candidateLabel->setWordWrap(true);
  m_candidateLabel->setText(tr("Merge queue: press Q for the nearest pair of clusters."));

  auto* right = new QWidget(page);
  auto* rightLayout = new QVBoxLayout(right);
  rightLayout->setContentsMargins(0, 0, 0, 0);
  rightLayout->addWidget(new QLabel(tr("<b>Sequences of the selection</b> (drag onto a cluster to move)"), right));
  rightLayout->addWidget(m_sequenceView, 1);
  auto* side = new QWidget(page);
  auto* sideLayout = new QVBoxLayout(side);
  sideLayout->setContentsMargins(0, 0, 0, 0);
  sideLayout->addWidget(new QLabel(tr("<b>Classes</b> (keys 1-9, 0 clears)"), side));
  sideLayout->addWidget(m_classList, 1);
  sideLayout->addWidget(m_candidateLabel);

  auto* split = new QSplitter(Qt::Horizontal, page);
  split->addWidget(m_clusterView);
  split->addWidget(right);
  split->addWidget(side);
  split->setStretchFactor(0, 3);
  split->setStretchFactor(1, 2);
  split->setStretchFactor(2, 0);
  auto* layout = new QVBoxLayout(page);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(bar);
  layout->addWidget(split, 1);

  m_stack->addWidget(m_placeholder);
  m_stack->addWidget(page);
  auto* outer = new QVBoxLayout(this);
  outer->setContentsMargins(0, 0, 0, 0);
  outer->addWidget(m_stack);

  connect(m_search, &QLineEdit::textChanged, this, [this](const QString& t) { m_proxy->setText(t); });
  connect(m_filter, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int i) {
    if (i < 0) return;
    if (i < kFixedFilters) m_proxy->setFilter(static_cast<ClusterProxyModel::Filter>(i));
    else m_proxy->setClassFilter(m_filter->itemData(i).toLongLong());
  });
  connect(m_sort, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int i) { setSortMode(i); });
  for (auto signal : {&QAbstractItemModel::rowsInserted, &QAbstractItemModel::rowsRemoved})
    connect(m_proxy, signal, this, [this] { updateProgress(); });
  connect(m_proxy, &QAbstractItemModel::modelReset, this, [this] { updateProgress(); });
  connect(m_proxy, &QAbstractItemModel::layoutChanged, this, [this] { updateProgress(); });
  connect(m_clusterView->selectionModel(), &QItemSelectionModel::selectionChanged, this,
          &Workbench::onClusterSelectionChanged);
  connect(m_clusters, &ClusterListModel::sequencesDropped, this,
          [this](const QVector<qint64>& seqs, qint64 cluster) { moveSequences(seqs, cluster); });
  // Repaint when thumbnails arrive (cheap: only visible items paint).
  connect(m_thumbs, &ThumbnailLoader::loaded, this, [this] {
    m_clusterView->viewport()->update();
    m_sequenceView->viewport()->update();
  });
  connect(m_classList, &QListWidget::itemActivated, this, [this](QListWidgetItem* item) {
    assignSelected(m_classList->row(item));
  });
  m_classList->setContextMenuPolicy(Qt::CustomContextMenu);
  connect(m_classList, &QWidget::customContextMenuRequested, this, [this](const QPoint& pos) {
    QListWidgetItem* item = m_classList->itemAt(pos);
    if (!item) return;
    qint64 id = item->data(Qt::UserRole).toLongLong();
    QString name = item->text().mid(3);
    QMenu menu(this);
    menu.addAction(tr("Assign the selected clusters"), this, [this, item] { assignSelected(m_classList->row(item)); });
    menu.addAction(tr("Show only this class"), this, [this, item] { m_filter->setCurrentIndex(kFixedFilters + m_classList->row(item)); });
    menu.addSeparator();
    menu.addAction(tr("Rename..."), this, [this, id, name] {
      bool ok = false;
      QString n = QInputDialog::getText(this, tr("Rename class"), tr("Name:"), QLineEdit::Normal, name, &ok);
      if (ok && !n.trimmed().isEmpty()) renameClass(id, n.trimmed());
    });
    menu.addAction(tr("Recolour..."), this, [this, id] {
      QColor c = QColorDialog::getColor(Qt::red, this, tr("Class colour"));
      if (c.isValid()) recolorClass(id, c.name());
    });
    menu.addAction(tr("Delete (its clusters lose the class)"), this, [this, id] { deleteClass(id); });
    menu.exec(m_classList->viewport()->mapToGlobal(pos));
  });
  // Hover plays a sequence through its patches.
  m_playTimer = new QTimer(this);
  m_playTimer->setInterval(350);
  connect(m_playTimer, &QTimer::timeout, this, [this] {
    QPoint pos = m_sequenceView->viewport()->mapFromGlobal(QCursor::pos());
    QModelIndex i = m_sequenceView->indexAt(pos);
    m_sequenceDelegate->setPlaying(i, ++m_playStep);
    if (i.isValid()) m_sequenceView->update(i);
  });
  m_playTimer->start();
  connect(m_undo, &QUndoStack::indexChanged, this, [this] { updateProgress(); });
  m_checkpointTimer = new QTimer(this);
  m_checkpointTimer->setInterval(15000);
  connect(m_checkpointTimer, &QTimer::timeout, this, &Workbench::startCheckpoint);
  m_externalTimer = new QTimer(this);
  m_externalTimer->setInterval(1000);
  connect(m_externalTimer, &QTimer::timeout, this, &Workbench::checkExternalChanges);

  buildActions();
  // The grid's single-key shortcuts (Return, Space, digits, letters) must not fire while a drop-down,
  // spin box or text field of the workbench has focus: there the key belongs to that widget
  // (Return in the filter drop-down once marked a cluster reviewed).
  for (QWidget* w : findChildren<QComboBox*>()) w->installEventFilter(this);
  for (QWidget* w : findChildren<QAbstractSpinBox*>()) w->installEventFilter(this);
  for (QWidget* w : findChildren<QLineEdit*>()) w->installEventFilter(this);
  m_stack->setCurrentWidget(m_placeholder);
}

bool Workbench::eventFilter(QObject* watched, QEvent* event) {
  if (event->type() == QEvent::ShortcutOverride) {
    auto* key = static_cast<QKeyEvent*>(event);
    if (!(key->modifiers() & (Qt::ControlModifier | Qt::AltModifier | Qt::MetaModifier)) && key->key() != Qt::Key_Escape &&
        !(key->key() >= Qt::Key_F1 && key->key() <= Qt::Key_F35)) {
      event->accept();  // the widget takes the key; the workbench's shortcut does not fire
      return true;
    }
  }
  return QWidget::eventFilter(watched, event);
}

Workbench::~Workbench() { closeProject(); }

QSortFilterProxyModel* Workbench::clusterProxy() const { return m_proxy; }

void Workbench::buildActions() {
  QAction* undo = m_undo->createUndoAction(this, tr("&Undo"));
  undo->setShortcut(QKeySequence::Undo);
  undo->setObjectName(QStringLiteral("undo"));
  QAction* redo = m_undo->createRedoAction(this, tr("&Redo"));
  redo->setShortcuts({QKeySequence(tr("Ctrl+Shift+Z")), QKeySequence(tr("Ctrl+Y"))});
  redo->setObjectName(QStringLiteral("redo"));
  for (QAction* a : {undo, redo}) {
    a->setShortcutContext(Qt::WidgetWithChildrenShortcut);
    QWidget::addAction(a);
    m_actions << a;
    m_actionById.insert(a->objectName(), a);
  }
  auto add = [this](const QString& id, const QString& text, const QKeySequence& key, std::function<void()> f) {
    auto* a = new QAction(text, this);
    a->setObjectName(id);
    a->setShortcut(key);
    a->setShortcutContext(Qt::WidgetWithChildrenShortcut);
    connect(a, &QAction::triggered, this, std::move(f));
    QWidget::addAction(a);
    m_actions << a;
    m_actionById.insert(id, a);
  };
  add(QStringLiteral("merge"), tr("&Merge selected clusters"), QKeySequence(tr("M")), [this] { mergeSelected(); });
  add(QStringLiteral("split"), tr("&Split selected cluster..."), QKeySequence(tr("S")), [this] {
    bool ok = false;
    int k = QInputDialog::getInt(this, tr("Split cluster"), tr("Split into how many clusters?"), 2, 2, 20, 1, &ok);
    if (ok) splitSelected(k, true);
  });
  add(QStringLiteral("move_new"), tr("Move selected sequences to a &new cluster"), QKeySequence(tr("N")),
      [this] { moveSelectedSequencesToNewCluster(); });
  add(QStringLiteral("move_to"), tr("Move selected sequences &to the cluster..."), QKeySequence(tr("T")), [this] {
    QVector<qint64> seqs = selectedSequences();
    if (seqs.isEmpty()) {
      refuse(this, m_lastError, tr("Select sequences in the right-hand view first."));
      return;
    }
    bool ok = false;
    int id = QInputDialog::getInt(this, tr("Move sequences"), tr("Target cluster number (#):"), 1, 1, 1 << 30, 1, &ok);
    if (ok) moveSequences(seqs, id);
  });
  add(QStringLiteral("review"), tr("Mark &reviewed / not reviewed"), QKeySequence(tr("R")), [this] { toggleReviewedSelected(); });
  add(QStringLiteral("junk"), tr("Discard as &junk / restore"), QKeySequence(tr("J")), [this] { toggleJunkSelected(); });
  add(QStringLiteral("not_same"), tr("Mark two clusters as not the same"), QKeySequence(tr("X")), [this] { markSelectedNotSame(); });
  add(QStringLiteral("rename"), tr("Re&name cluster..."), QKeySequence(tr("F2")), [this] {
    bool ok = false;
    QString name = QInputDialog::getText(this, tr("Rename cluster"), tr("Name:"), QLineEdit::Normal, QString(), &ok);
    if (ok) renameSelected(name);
  });
  add(QStringLiteral("new_class"), tr("New &class..."), QKeySequence(tr("C")), [this] {
    bool ok = false;
    QString name = QInputDialog::getText(this, tr("New class"), tr("Class name:"), QLineEdit::Normal, QString(), &ok);
    if (ok && !name.trimmed().isEmpty()) createClass(name.trimmed());
  });
  add(QStringLiteral("next"), tr("Next cluster not reviewed"), QKeySequence(Qt::Key_Space), [this] { selectNextUnreviewed(); });
  add(QStringLiteral("review_next"), tr("Mark reviewed and go to the next"), QKeySequence(Qt::Key_Return), [this] {
    auto sel = selectedClusters();
    if (!sel.empty()) {
      bool anyUnreviewed = false;
      for (auto id : sel) anyUnreviewed |= !m_clusters->clusterAt(m_clusters->rowOf(id)).reviewed;
      if (anyUnreviewed) toggleReviewedSelected();
    }
    selectNextUnreviewed();
  });
  add(QStringLiteral("queue"), tr("Merge &queue: next candidate pair"), QKeySequence(tr("Q")), [this] { nextCandidate(); });
  add(QStringLiteral("accept"), tr("Merge queue: &accept (merge the pair)"), QKeySequence(tr("A")), [this] { acceptCandidate(); });
  add(QStringLiteral("reject"), tr("Merge queue: reject the pair (&don't ask again)"), QKeySequence(tr("D")), [this] { rejectCandidate(); });
  add(QStringLiteral("frame"), tr("Show the source &frame of the sequence"), QKeySequence(tr("F")),
      [this] { showFrameOfSelection(); });
  add(QStringLiteral("suggest"), tr("Suggested &classes for unlabelled clusters..."), QKeySequence(tr("G")),
      [this] { showSuggestions(); });
  add(QStringLiteral("exemplar"), tr("Use the sequence as &exemplar of the search"), QKeySequence(tr("E")),
      [this] { useSelectionAsExemplar(false); });
  add(QStringLiteral("exemplar_negative"), tr("Use the sequence as negative exemplar (\"not this\")"),
      QKeySequence(tr("Shift+E")), [this] { useSelectionAsExemplar(true); });
  add(QStringLiteral("exemplar_all"), tr("Use every patch of the sequence as exemplars"), QKeySequence(),
      [this] { useSelectionAsExemplar(false, true); });
  add(QStringLiteral("find"), tr("&Find cluster or class"), QKeySequence::Find, [this] {
    m_search->setFocus();
    m_search->selectAll();
  });
  add(QStringLiteral("help"), tr("Keyboard &help"), QKeySequence(Qt::Key_F1), [this] { showHelp(); });
  for (int k = 0; k <= 9; ++k) {
    add(QStringLiteral("class_%1").arg(k), k == 0 ? tr("Clear the class of the selection") : tr("Assign class %1").arg(k),
        QKeySequence(Qt::Key_0 + k), [this, k] { assignSelected(k - 1); });
  }
}

bool Workbench::setProject(const QString& path) {
  closeProject();
  m_path = path;
  try {
    m_project = Project::open(path.toStdString(), OpenMode::ReadWrite);
    m_curation = std::make_unique<Curation>(*m_project);
  } catch (const std::exception& e) {
    m_curation.reset();
    m_lastError = QString::fromUtf8(e.what());
    m_placeholder->setText(tr("<h3>No clustering to curate</h3><p>%1</p>").arg(m_lastError.toHtmlEscaped()));
    m_stack->setCurrentWidget(m_placeholder);
    m_clusters->load(nullptr, nullptr);
    m_sequences->setProject(nullptr);
    if (m_project) Q_EMIT connectionOpened();
    return false;
  }
  m_thumbs->setProject(path);
  try {
    m_project->db().exec("PRAGMA wal_autocheckpoint=0");
  } catch (const std::exception&) {
  }
  m_checkpointTimer->start();
  m_externalTimer->start();
  m_secondsBefore = m_project->db().queryInt("SELECT coalesce((SELECT CAST(value AS INTEGER) FROM meta WHERE key = 'curation_seconds'), 0)");
  m_session.start();
  m_sequences->setProject(m_project.get());
  m_sequences->setOrderer([this](const std::vector<std::int64_t>& ids) {
    return m_curation ? orderByAtypicality(*m_project, *m_curation, ids) : ids;
  });
  resync();
  m_stack->setCurrentIndex(1);
  if (m_proxy->rowCount() > 0) m_clusterView->setCurrentIndex(m_proxy->index(0, 0));
  Q_EMIT connectionOpened();
  return true;
}

void Workbench::saveTimeSpent() {
  if (!m_project || !m_session.isValid()) return;
  try {
    auto& s = m_project->db().prepare("INSERT INTO meta(key, value) VALUES ('curation_seconds', ?) "
                                      "ON CONFLICT(key) DO UPDATE SET value = excluded.value");
    s.bind(1, std::to_string(m_secondsBefore + m_session.elapsed() / 1000)).run();
  } catch (const std::exception&) {
    // A read-only project simply does not record the time.
  }
}

void Workbench::startCheckpoint() {
  if (m_path.isEmpty() || !m_project) return;
  if (m_checkpoint.valid() && m_checkpoint.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
  std::string path = m_path.toStdString();
  m_checkpoint = std::async(std::launch::async, [path] {
    try {
      Database db(path, OpenMode::ReadWrite, 100);
      db.exec("PRAGMA wal_checkpoint(PASSIVE)");
    } catch (const std::exception&) {
      // Busy or read-only: the next timer tick (or closing the project) checkpoints.
    }
  });
}

void Workbench::closeProject() {
  if (m_project) Q_EMIT connectionClosing();
  if (m_checkpointTimer) m_checkpointTimer->stop();
  if (m_externalTimer) m_externalTimer->stop();
  m_seenVersion = -1;
  if (m_checkpoint.valid()) m_checkpoint.wait();
  saveTimeSpent();
  m_undo->clear();
  m_clusters->load(nullptr, nullptr);
  m_sequences->setProject(nullptr);
  m_thumbs->setProject(QString());
  m_assistant.reset();
  m_curation.reset();
  m_project.reset();
  m_candidate = {0, 0};
  if (m_stack) m_stack->setCurrentWidget(m_placeholder);
}

void Workbench::resync() {
  if (!m_curation) return;
  m_resyncQueued = false;
  auto selected = selectedClusters();
  m_replaying = true;
  m_undo->clear();
  int done = 0;
  try {
    for (const auto& e : m_curation->history()) {
      if (e.state == 2) continue;
      m_undo->push(new EditCommand(this, QString::fromStdString(e.summary)));
      if (e.state == 0) ++done;
    }
    m_undo->setIndex(done);
  } catch (const std::exception& e) {
    m_lastError = QString::fromUtf8(e.what());
  }
  m_undo->setClean();
  m_replaying = false;
  m_seenVersion = dataVersion();
  ReadTransaction snapshot(m_project->db());
  m_clusters->load(m_project.get(), m_curation.get());
  try {
    m_assistant = std::make_unique<Assistant>(*m_project, *m_curation);
    m_assistantError.clear();
  } catch (const std::exception& e) {
    m_assistant.reset();
    m_assistantError = QString::fromUtf8(e.what());
  }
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
    while (m_filter->count() > kFixedFilters) m_filter->removeItem(kFixedFilters);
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
  if (first.isValid()) m_clusterView->selectionModel()->setCurrentIndex(first, QItemSelectionModel::NoUpdate);
  m_clusterView->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
  if (first.isValid()) m_clusterView->scrollTo(first);
}

void Workbench::onClusterSelectionChanged() {
  if (!m_curation) return;
  ReadTransaction snapshot(m_project->db());
  m_sequences->showClusters(selectedClusters());
}

void Workbench::setSortMode(int mode) {
  auto sort = static_cast<ClusterProxyModel::Sort>(mode);
  if (m_sort->currentIndex() != mode) m_sort->setCurrentIndex(mode);
  if (sort == ClusterProxyModel::LeastCohesive && m_curation) {
    QHash<qint64, double> scores;
    try {
      for (auto& [id, c] : clusterCohesion(*m_project, *m_curation)) scores.insert(id, c);
    } catch (const std::exception& e) {
      Q_EMIT statusMessage(QString::fromUtf8(e.what()));
    }
    m_proxy->setScores(scores);
  } else if (sort == ClusterProxyModel::MostSimilar) {
    QHash<qint64, double> scores;
    auto sel = selectedClusters();
    if (m_assistant && !sel.empty()) {
      for (int r = 0; r < m_clusters->rowCount(); ++r) {
        qint64 id = m_clusters->idAt(r);
        try {
          scores.insert(id, id == sel[0] ? 2.0 : m_assistant->similarity(sel[0], id));
        } catch (const std::exception&) {
        }
      }
    } else {
      Q_EMIT statusMessage(m_assistant ? tr("Select a cluster to compare with.") : tr("Similarity needs embeddings."));
    }
    m_proxy->setScores(scores);
  }
  m_proxy->setSort(sort);
  auto sel = selectedClusters();
  if (!sel.empty()) {
    QModelIndex i = m_proxy->mapFromSource(m_clusters->index(m_clusters->rowOf(sel[0])));
    if (i.isValid()) m_clusterView->scrollTo(i);
  }
}

bool Workbench::showFrameOfSelection() {
  if (!m_project) return false;
  qint64 patch = 0;
  QModelIndex cur = m_sequenceView->currentIndex();
  if (!cur.isValid() && m_sequences->rowCount() > 0) cur = m_sequences->index(0);
  if (!cur.isValid()) return refuse(this, m_lastError, tr("Select a cluster or a sequence first."));
  QVariantList patches = cur.data(PatchIdsRole).toList();
  if (patches.isEmpty()) return false;
  patch = patches.first().toLongLong();
  try {
    PatchLocation loc = locatePatch(*m_project, patch);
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
    return refuse(this, m_lastError, QString::fromUtf8(e.what()));
  }
  return true;
}

void Workbench::applyResult(const EditResult& result) {
  ReadTransaction snapshot(m_project->db());  // every re-read below under one shared lock
  if (m_assistant && result.membersChanged) m_assistant->update(result);  // classes are read at query time
  m_clusters->apply(result);
  m_sequences->apply(result);
  if (result.classesChanged) rebuildClassList();
  // New clusters of a split or move get selected together with the target.
  if (!result.addedClusters.empty()) {
    QVector<qint64> sel;
    for (auto id : result.changedClusters) sel << id;
    for (auto id : result.addedClusters) sel << id;
    selectClusters(sel);
  }
  updateProgress();
}

void Workbench::reportError(const QString& what, const QString& message) {
  m_lastError = message;
  Q_EMIT errorOccurred(tr("%1 failed: %2").arg(what, message));
  // The stack may have moved without the project: rebuild both from the journal.
  if (!m_resyncQueued) {
    m_resyncQueued = true;
    QTimer::singleShot(0, this, &Workbench::reloadFromProject);
  }
}

bool Workbench::push(const QString& text, std::function<EditResult(Curation&)> edit) {
  if (refuseIfChangedElsewhere(text)) return false;
  m_lastError.clear();
  auto* cmd = new EditCommand(this, text, std::move(edit));
  m_undo->push(cmd);  // runs redo(); an obsolete (failed or empty) command is dropped by the stack
  return m_lastError.isEmpty();
}

std::int64_t Workbench::dataVersion() {
  if (!m_project) return -1;
  try {
    return m_project->db().queryInt("PRAGMA data_version");
  } catch (const std::exception&) {
    return m_seenVersion;  // unreadable now (deleted, locked): edits will say why
  }
}

bool Workbench::refuseIfChangedElsewhere(const QString& what) {
  if (!changedElsewhere()) return false;
  reloadFromProject();
  m_lastError = tr("%1 was not applied: the project was changed by another window or program, and this view "
                   "was reloaded to show it. Check the clusters and repeat the edit if it still applies.")
                    .arg(what);
  Q_EMIT errorOccurred(m_lastError);
  return true;
}

bool Workbench::changedElsewhere() { return m_curation && !m_replaying && dataVersion() != m_seenVersion; }

void Workbench::reloadFromProject() {
  if (!m_curation) return;
  std::int64_t current = 0;
  try {
    current = m_project->db().queryInt("SELECT coalesce((SELECT id FROM clusterings WHERE is_current = 1), 0)");
  } catch (const std::exception&) {
    resync();
    return;
  }
  if (current != m_curation->clusteringId()) {
    // Re-clustered elsewhere: reopen on the new current clustering (the old one keeps its edits).
    setProject(m_path);
    Q_EMIT statusMessage(tr("Another window or program made a new clustering current; it is shown now."));
    return;
  }
  resync();
}

void Workbench::checkExternalChanges() {
  if (!changedElsewhere()) return;
  reloadFromProject();
  Q_EMIT statusMessage(tr("The project was changed by another window or program; the view was reloaded."));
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
  p.secondsSpent = m_secondsBefore + (m_session.isValid() ? m_session.elapsed() / 1000 : 0);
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
  m_progressLabel->setText(text);
  Q_EMIT progressChanged(text);
}

// --- edits -----------------------------------------------------------------------------------


bool Workbench::mergeSelected() {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.size() < 2) return refuse(this, m_lastError, tr("Select two or more clusters to merge (Ctrl+click, Shift+click)."));
  return push(tr("Merge %1 clusters").arg(ids.size()), [ids](Curation& c) { return c.merge(ids); });
}

bool Workbench::splitSelected(int k, bool preview) {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.size() != 1) return refuse(this, m_lastError, tr("Select exactly one cluster to split."));
  std::vector<std::vector<std::int64_t>> groups;
  try {
    groups = proposeSplit(*m_project, *m_curation, ids[0], k);
  } catch (const std::exception& e) {
    return refuse(this, m_lastError, QString::fromUtf8(e.what()));
  }
  if (preview) {
    QDialog dlg(this);
    dlg.setWindowTitle(tr("Split preview"));
    auto* layout = new QVBoxLayout(&dlg);
    layout->addWidget(new QLabel(tr("Ward on the members' embeddings proposes %1 groups:").arg(groups.size()), &dlg));
    auto* row = new QHBoxLayout;
    for (size_t g = 0; g < groups.size(); ++g) {
      auto* col = new QVBoxLayout;
      col->addWidget(new QLabel(tr("<b>Group %1</b>: %2 sequences").arg(g + 1).arg(groups[g].size()), &dlg));
      auto* strip = new QLabel(&dlg);
      QPixmap pm(4 * 66, 66 * ((std::min<size_t>(groups[g].size(), 12) + 3) / 4));
      pm.fill(Qt::white);
      QPainter p(&pm);
      for (size_t i = 0; i < std::min<size_t>(groups[g].size(), 12); ++i) {
        auto& q = m_project->db().prepare("SELECT id FROM patches WHERE sequence_id = ? AND ord = 0");
        q.bind(1, groups[g][i]);
        qint64 patch = q.step() ? q.int64(0) : 0;
        q.reset();
        QImage img = m_thumbs->patch(patch);
        QRect r(static_cast<int>(i % 4) * 66, static_cast<int>(i / 4) * 66, 64, 64);
        if (img.isNull()) p.fillRect(r, QColor(40, 60, 75));
        else p.drawImage(r, img);
      }
      p.end();
      strip->setPixmap(pm);
      col->addWidget(strip);
      col->addStretch();
      row->addLayout(col);
    }
    layout->addLayout(row);
    auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, &dlg);
    buttons->button(QDialogButtonBox::Ok)->setText(tr("Split"));
    connect(buttons, &QDialogButtonBox::accepted, &dlg, &QDialog::accept);
    connect(buttons, &QDialogButtonBox::rejected, &dlg, &QDialog::reject);
    layout->addWidget(buttons);
    if (dlg.exec() != QDialog::Accepted) return false;
  }
  std::int64_t cluster = ids[0];
  return push(tr("Split cluster into %1").arg(groups.size()), [cluster, groups](Curation& c) { return c.split(cluster, groups); });
}

bool Workbench::moveSelectedSequencesToNewCluster() {
  QVector<qint64> seqs = selectedSequences();
  if (seqs.isEmpty()) return refuse(this, m_lastError, tr("Select sequences in the right-hand view first."));
  return moveSequences(seqs, 0);
}

bool Workbench::moveSequences(const QVector<qint64>& seqs, qint64 cluster) {
  if (!m_curation || seqs.isEmpty()) return false;
  std::vector<std::int64_t> ids(seqs.begin(), seqs.end());
  return push(cluster ? tr("Move %1 sequences").arg(seqs.size()) : tr("Move %1 sequences to a new cluster").arg(seqs.size()),
       [ids, cluster](Curation& c) { return c.moveSequences(ids, cluster); });
}

bool Workbench::assignSelected(int classIndex) {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.empty()) return refuse(this, m_lastError, tr("Select clusters first."));
  std::int64_t classId = 0;
  if (classIndex >= 0) {
    if (classIndex >= m_classList->count())
      return refuse(this, m_lastError, tr("There is no class %1 yet: create one with C.").arg(classIndex + 1));
    classId = m_classList->item(classIndex)->data(Qt::UserRole).toLongLong();
  }
  QString name = classIndex >= 0 ? m_classList->item(classIndex)->text().mid(3) : tr("no class");
  return push(tr("Assign %1 clusters to %2").arg(ids.size()).arg(name), [ids, classId](Curation& c) { return c.assignClass(ids, classId); });
}

bool Workbench::toggleReviewedSelected() {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.empty()) return refuse(this, m_lastError, tr("Select clusters first."));
  bool all = true;
  for (auto id : ids) all &= m_clusters->clusterAt(m_clusters->rowOf(id)).reviewed;
  return push(all ? tr("Mark not reviewed") : tr("Mark reviewed"), [ids, all](Curation& c) { return c.setReviewed(ids, !all); });
}

bool Workbench::toggleJunkSelected() {
  if (!m_curation) return false;
  auto ids = selectedClusters();
  if (ids.empty()) return refuse(this, m_lastError, tr("Select clusters first."));
  bool all = true;
  for (auto id : ids) all &= m_clusters->clusterAt(m_clusters->rowOf(id)).junk;
  return push(all ? tr("Restore %1 clusters").arg(ids.size()) : tr("Discard %1 clusters").arg(ids.size()),
       [ids, all](Curation& c) { return c.setJunk(ids, !all); });
}

bool Workbench::renameSelected(const QString& name) {
  auto ids = selectedClusters();
  if (!m_curation || ids.size() != 1) return refuse(this, m_lastError, tr("Select one cluster to rename."));
  std::int64_t id = ids[0];
  std::string n = name.toStdString();
  return push(tr("Rename cluster"), [id, n](Curation& c) { return c.renameCluster(id, n); });
}

bool Workbench::markSelectedNotSame() {
  auto ids = selectedClusters();
  if (!m_curation || ids.size() != 2) return refuse(this, m_lastError, tr("Select exactly two clusters."));
  return push(tr("Mark not the same"), [ids](Curation& c) { return c.link(ids[0], ids[1], "not_same"); });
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
      m_clusterView->selectionModel()->setCurrentIndex(i, QItemSelectionModel::ClearAndSelect);
      m_clusterView->scrollTo(i);
      return true;
    }
  }
  Q_EMIT statusMessage(tr("Every cluster is reviewed."));
  return false;
}

bool Workbench::nextCandidate() {
  if (!m_curation) return false;
  if (!m_assistant) return refuse(this, m_lastError, tr("The merge queue needs embeddings: %1").arg(m_assistantError));
  try {
    auto c = m_assistant->mergeCandidates(1);
    if (c.empty()) {
      m_candidate = {0, 0};
      m_candidateLabel->setText(tr("Merge queue: no candidate pair left."));
      return false;
    }
    m_candidate = {c[0].a, c[0].b};
  } catch (const std::exception& e) {
    return refuse(this, m_lastError, QString::fromUtf8(e.what()));
  }
  selectClusters({m_candidate.first, m_candidate.second});
  m_candidateLabel->setText(tr("Merge queue: clusters %1 and %2 look alike. A merges, D rejects, Q skips.")
                                .arg(m_candidate.first)
                                .arg(m_candidate.second));
  return true;
}

bool Workbench::acceptCandidate() {
  if (!m_candidate.first) return refuse(this, m_lastError, tr("Press Q for a candidate pair first."));
  std::vector<std::int64_t> ids{m_candidate.first, m_candidate.second};
  m_candidate = {0, 0};
  const bool ok = push(tr("Merge suggested pair"), [ids](Curation& c) { return c.merge(ids); });
  nextCandidate();
  return ok;
}

bool Workbench::rejectCandidate() {
  if (!m_candidate.first) return refuse(this, m_lastError, tr("Press Q for a candidate pair first."));
  auto pair = m_candidate;
  m_candidate = {0, 0};
  const bool ok = push(tr("Reject suggested pair"), [pair](Curation& c) { return c.link(pair.first, pair.second, "rejected"); });
  nextCandidate();
  return ok;
}

QVector<QPair<qint64, qint64>> Workbench::suggestionPage(int pageSize, QSet<qint64>* noFit) {
  QVector<QPair<qint64, qint64>> page;
  if (!m_assistant) {
    refuse(this, m_lastError, tr("Class suggestions need embeddings: %1").arg(m_assistantError));
    return page;
  }
  try {
    for (const auto& s : m_assistant->classSuggestions()) {
      if (page.size() >= pageSize) break;
      page << qMakePair<qint64, qint64>(s.cluster, s.classId);
      if (noFit && !s.fits) noFit->insert(s.cluster);
    }
  } catch (const std::exception& e) {
    refuse(this, m_lastError, QString::fromUtf8(e.what()));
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
  if (seqs.isEmpty()) return refuse(this, m_lastError, tr("Select sequences in the right-hand view first."));
  Q_EMIT exemplarsRequested(seqs, negative, allPatches);
  return true;
}

bool Workbench::confirmSuggestions(const QVector<QPair<qint64, qint64>>& page) {
  if (!m_curation || page.isEmpty()) return false;
  if (refuseIfChangedElsewhere(tr("Confirm %1 suggested classes").arg(page.size()))) return false;
  QHash<qint64, std::vector<std::int64_t>> byClass;
  for (const auto& p : page) byClass[p.second].push_back(p.first);
  m_undo->beginMacro(tr("Confirm %1 suggested classes").arg(page.size()));
  for (auto it = byClass.begin(); it != byClass.end(); ++it) {
    std::vector<std::int64_t> ids = it.value();
    std::int64_t cls = it.key();
    push(tr("Assign %1 clusters").arg(ids.size()), [ids, cls](Curation& c) {
      EditResult a = c.assignClass(ids, cls);
      return a;
    });
  }
  m_undo->endMacro();
  return true;
}

void Workbench::showSuggestions() {
  m_lastError.clear();
  QSet<qint64> noFit;
  auto page = suggestionPage(24, &noFit);
  if (page.isEmpty()) return;
  QDialog dlg(this);
  dlg.setObjectName(QStringLiteral("suggestionsDialog"));
  dlg.setWindowTitle(tr("Suggested classes (least confident first)"));
  auto* layout = new QVBoxLayout(&dlg);
  auto* status = new QLabel(&dlg);
  status->setObjectName(QStringLiteral("suggestionsStatus"));
  status->setWordWrap(true);
  layout->addWidget(status);
  auto* list = new QListWidget(&dlg);
  list->setViewMode(QListView::IconMode);
  list->setIconSize(QSize(96, 96));
  list->setGridSize(QSize(150, 140));
  list->setResizeMode(QListView::Adjust);
  auto classes = m_curation->classes();
  // Each tile shows up to four patches of its cluster; patches not decoded yet are loaded now (not
  // only those the main grid has scrolled past), and the page cannot be confirmed until every tile
  // is drawn: a blank tile must never be confirmed blind.
  struct Tile {
    QListWidgetItem* item;
    QVector<qint64> reps;
  };
  std::vector<Tile> tiles;
  for (const auto& p : page) {
    Tile t;
    int row = m_clusters->rowOf(p.first);
    if (row >= 0)
      for (const QVariant& v : m_clusters->index(row).data(PatchIdsRole).toList())
        if (t.reps.size() < 4) t.reps << v.toLongLong();
    QString name;
    for (const auto& c : classes)
      if (c.id == p.second) name = QString::fromStdString(c.name);
    t.item = new QListWidgetItem(tr("#%1 → %2").arg(p.first).arg(name), list);
    if (noFit.contains(p.first)) {
      // Said on the tile: the nearest class is still far (what it shows may be a class not made yet).
      t.item->setText(tr("#%1 → %2 ?").arg(p.first).arg(name));
      t.item->setForeground(QColor(190, 40, 40));
      t.item->setToolTip(tr("No existing class fits well: this cluster is less like '%1' than two of your classes are like "
                            "each other. Check it, or give it a new class (C) instead of confirming.")
                             .arg(name));
    }
    t.item->setData(Qt::UserRole, QVariant::fromValue<qint64>(p.first));
    t.item->setData(Qt::UserRole + 1, QVariant::fromValue<qint64>(p.second));
    tiles.push_back(t);
  }
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, &dlg);
  QPushButton* confirm = buttons->button(QDialogButtonBox::Ok);
  confirm->setText(tr("Confirm page"));
  QSet<qint64> failed;  // patches the loader could not decode: drawn as a cross, not waited for
  const int noFitCount = noFit.size();
  auto refresh = [this, &tiles, &failed, confirm, status, noFitCount] {
    int waiting = 0;
    for (const Tile& t : tiles) {
      QPixmap pm(96, 96);
      pm.fill(QColor(40, 60, 75));
      QPainter painter(&pm);
      bool complete = true;
      for (int i = 0; i < t.reps.size(); ++i) {
        const QRect cell((i % 2) * 48, (i / 2) * 48, 48, 48);
        if (failed.contains(t.reps[i])) {
          painter.setPen(QPen(QColor(200, 60, 60), 2));
          painter.drawLine(cell.topLeft(), cell.bottomRight());
          painter.drawLine(cell.topRight(), cell.bottomLeft());
          continue;
        }
        const QImage img = m_thumbs->patch(t.reps[i]);
        if (img.isNull()) complete = false;
        else painter.drawImage(cell, img);
      }
      painter.end();
      t.item->setIcon(QIcon(pm));
      waiting += !complete;
    }
    confirm->setEnabled(waiting == 0);
    status->setText(waiting ? tr("Loading the thumbnails of %1 of %2 tiles; the page can be confirmed once every tile is "
                                 "drawn.")
                                  .arg(waiting)
                                  .arg(tiles.size())
                            : tr("Check each tile's class. Clicking a tile changes it to the next class; confirm the "
                                 "page with Enter (Esc: nothing changes).") +
                                  (noFitCount ? tr(" %1 tile(s) marked ? fit no existing class well.").arg(noFitCount) : QString()));
  };
  connect(m_thumbs, &ThumbnailLoader::loaded, &dlg, [this, &failed, &refresh](qint64 id) {
    if (!m_thumbs->isCached(id)) failed.insert(id);
    refresh();
  });
  refresh();
  // Clicking a tile cycles its class (a correction is one click per step).
  connect(list, &QListWidget::itemClicked, &dlg, [list, classes](QListWidgetItem* item) {
    qint64 cur = item->data(Qt::UserRole + 1).toLongLong();
    size_t at = 0;
    for (size_t i = 0; i < classes.size(); ++i)
      if (classes[i].id == cur) at = i;
    const auto& next = classes[(at + 1) % classes.size()];
    item->setData(Qt::UserRole + 1, QVariant::fromValue<qint64>(next.id));
    item->setText(QObject::tr("#%1 → %2").arg(item->data(Qt::UserRole).toLongLong()).arg(QString::fromStdString(next.name)));
  });
  layout->addWidget(list, 1);
  connect(buttons, &QDialogButtonBox::accepted, &dlg, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, &dlg, &QDialog::reject);
  layout->addWidget(buttons);
  dlg.resize(720, 520);
  if (dlg.exec() != QDialog::Accepted) return;
  QVector<QPair<qint64, qint64>> confirmed;
  for (int i = 0; i < list->count(); ++i)
    confirmed << qMakePair(list->item(i)->data(Qt::UserRole).toLongLong(), list->item(i)->data(Qt::UserRole + 1).toLongLong());
  confirmSuggestions(confirmed);
}

void Workbench::showHelp() {
  QString html = tr("<h3>Keyboard</h3><table cellspacing=4>");
  for (QAction* a : m_actions) {
    if (a->shortcut().isEmpty()) continue;
    html += QStringLiteral("<tr><td><b>%1</b></td><td>%2</td></tr>")
                .arg(a->shortcut().toString(QKeySequence::NativeText).toHtmlEscaped(), a->text().remove(QLatin1Char('&')).toHtmlEscaped());
  }
  html += tr("</table><p>Click, Shift+click and Ctrl+click select ranges and several tiles; arrow keys move; "
             "drag sequences onto a tile to move them.</p>");
  auto* box = new QMessageBox(QMessageBox::NoIcon, tr("Merge workbench keys"), html, QMessageBox::Close, this);
  box->setObjectName(QStringLiteral("helpOverlay"));
  box->setAttribute(Qt::WA_DeleteOnClose);
  box->open();
}

}  // namespace reef::ui
