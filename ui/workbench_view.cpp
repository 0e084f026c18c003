// The workbench's widgets, layout, key handling and action table (ui/workbench.h); the session and
// the edits are in workbench.cpp, the dialogs in workbench_dialogs.cpp.
#include "ui/widget_actions.h"
#include "ui/workbench.h"

#include <functional>
#include <QAbstractItemView>
#include <QAbstractSpinBox>
#include <QAction>
#include <QApplication>
#include <QComboBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QDragMoveEvent>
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
#include <QUndoStack>
#include <QVBoxLayout>
#include <QWheelEvent>
#include <QSettings>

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
#include "ui/message_banner.h"
#include "ui/thumbnail_loader.h"

namespace reef::ui {

namespace {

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

Workbench::Workbench(ProjectSession* session, QWidget* parent) : QWidget(parent), m_session(session) {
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
  m_clusterDelegate = new ClusterDelegate(m_thumbs, this);
  m_clusterView->setItemDelegate(m_clusterDelegate);
  m_clusterView->setGridSize(m_clusterDelegate->tileSize() + QSize(6, 6));
  m_clusterView->viewport()->installEventFilter(this);  // Ctrl+wheel zooms, the lit drop target
  // QListView::setMovement(Static) (makeIconView) turns drops off on the viewport, where an item
  // view takes them: without this no drag of sequences onto a tile ever arrived (seen in a test
  // that drops through the viewport as a real drag does).
  m_clusterView->viewport()->setAcceptDrops(true);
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
  m_candidateLabel->setObjectName(QStringLiteral("mergeQueueHint"));
  // The merge queue's pair is what the person acts on with A / D: a boxed, readable hint.
  m_candidateLabel->setStyleSheet(
      QStringLiteral("QLabel { background: #fff4c2; border: 1px solid #d9b84a; border-radius: 3px; padding: 6px; }"));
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
  split->setObjectName(QStringLiteral("workbenchSplitter"));
  m_splitter = split;
  split->addWidget(m_clusterView);
  split->addWidget(right);
  split->addWidget(side);
  split->setStretchFactor(0, 3);
  split->setStretchFactor(1, 2);
  split->setStretchFactor(2, 0);
  // What an edit did, or why it was refused: a banner right above the grid, where the person looks.
  m_messageBanner = new MessageBanner(page);
  m_messageBanner->setObjectName(QStringLiteral("workbenchMessage"));
  connect(this, &Workbench::statusMessage, m_messageBanner, &MessageBanner::showMessage);
  auto* layout = new QVBoxLayout(page);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(bar);
  layout->addWidget(m_messageBanner);
  layout->addWidget(split, 1);

  m_stack->addWidget(m_placeholder);
  m_stack->addWidget(page);
  auto* outer = new QVBoxLayout(this);
  outer->setContentsMargins(0, 0, 0, 0);
  outer->addWidget(m_stack);

  // A new search text or filter keeps the selected clusters that are still in the view selected,
  // and scrolls to them (the view alone would lose the selection and jump to the top).
  auto keepSelection = [this](const std::function<void()>& change) {
    QVector<qint64> keep;
    for (auto id : selectedClusters()) keep << id;
    change();
    selectClusters(keep);
  };
  connect(m_search, &QLineEdit::textChanged, this,
          [this, keepSelection](const QString& t) { keepSelection([&] { m_proxy->setText(t); }); });
  connect(m_filter, qOverload<int>(&QComboBox::currentIndexChanged), this, [this, keepSelection](int i) {
    if (i < 0) return;
    keepSelection([&] {
      if (i < ClusterProxyModel::kFixedFilters) m_proxy->setFilter(static_cast<ClusterProxyModel::Filter>(i));
      else m_proxy->setClassFilter(m_filter->itemData(i).toLongLong());
    });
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
    menu.addAction(tr("Show only this class"), this, [this, item] { m_filter->setCurrentIndex(ClusterProxyModel::kFixedFilters + m_classList->row(item)); });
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
  connect(m_session->curationUndo(), &QUndoStack::indexChanged, this, [this] { updateProgress(); });
  connect(m_session, &ProjectSession::opened, this, [this] { loadClustering(); });
  connect(m_session, &ProjectSession::aboutToClose, this, [this] { unload(); });
  connect(m_session, &ProjectSession::changedExternally, this, [this] { onChangedExternally(); });

  buildActions();
  // The grid's single-key shortcuts (Return, Space, digits, letters) must not fire while a drop-down,
  // spin box or text field of the workbench has focus: there the key belongs to that widget
  // (Return in the filter drop-down once marked a cluster reviewed).
  // An open drop-down's list is a popup of its own: Return there picks the entry (it also marked
  // the current cluster reviewed, seen in the real window), so its view is filtered as well.
  for (QComboBox* c : findChildren<QComboBox*>()) {
    c->installEventFilter(this);
    c->view()->installEventFilter(this);
  }
  for (QWidget* w : findChildren<QAbstractSpinBox*>()) w->installEventFilter(this);
  for (QWidget* w : findChildren<QLineEdit*>()) w->installEventFilter(this);
  m_stack->setCurrentWidget(m_placeholder);
  if (m_session->isOpen()) loadClustering();
}

bool Workbench::eventFilter(QObject* watched, QEvent* event) {
  if (m_clusterView && watched == m_clusterView->viewport() && m_clusterDelegate &&
      (event->type() == QEvent::DragMove || event->type() == QEvent::DragLeave || event->type() == QEvent::Drop)) {
    // Light the tile a drag of sequences would drop onto (the view handles the drop itself).
    QModelIndex target;
    if (event->type() == QEvent::DragMove) target = m_clusterView->indexAt(static_cast<QDragMoveEvent*>(event)->pos());
    if (target != m_clusterDelegate->dropTarget()) {
      m_clusterDelegate->setDropTarget(target);
      m_clusterView->viewport()->update();
    }
    return false;
  }
  if (event->type() == QEvent::Wheel && m_clusterView && watched == m_clusterView->viewport()) {
    auto* wheel = static_cast<QWheelEvent*>(event);
    if (wheel->modifiers() & Qt::ControlModifier) {
      if (wheel->angleDelta().y() != 0) zoomTiles(wheel->angleDelta().y() > 0 ? 1 : -1);
      return true;
    }
  }
  if (event->type() == QEvent::ShortcutOverride) {
    auto* key = static_cast<QKeyEvent*>(event);
    if (!(key->modifiers() & (Qt::ControlModifier | Qt::AltModifier | Qt::MetaModifier)) && key->key() != Qt::Key_Escape &&
        !(key->key() >= Qt::Key_F1 && key->key() <= Qt::Key_F35)) {
      event->accept();  // the widget takes the key; the workbench's shortcut does not fire
      // An open drop-down list's own filter picks the entry on this very event (Qt's combo
      // container handles Return in ShortcutOverride): let it run.
      return !qobject_cast<QAbstractItemView*>(watched);
    }
  }
  return QWidget::eventFilter(watched, event);
}

void Workbench::buildActions() {
  QAction* undo = m_session->curationUndo()->createUndoAction(this, tr("&Undo"));
  undo->setShortcut(QKeySequence::Undo);
  undo->setObjectName(QStringLiteral("undo"));
  QAction* redo = m_session->curationUndo()->createRedoAction(this, tr("&Redo"));
  redo->setShortcuts({QKeySequence(tr("Ctrl+Shift+Z")), QKeySequence(tr("Ctrl+Y"))});
  redo->setObjectName(QStringLiteral("redo"));
  for (QAction* a : {undo, redo}) {
    a->setShortcutContext(Qt::WidgetWithChildrenShortcut);
    QWidget::addAction(a);
    m_actions << a;
    m_actionById.insert(a->objectName(), a);
  }
  auto add = [this](const QString& id, const QString& text, const QKeySequence& key, std::function<void()> f) {
    QAction* a = addPanelAction(this, this, id, text, key, std::move(f));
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
      refuse(tr("Select sequences in the right-hand view first."));
      return;
    }
    // The clusters in the overview's order, with no default: Enter by reflex must not move anything.
    QStringList items{tr("(choose the target cluster)")};
    QVector<qint64> ids{0};
    for (int r = 0; r < m_proxy->rowCount(); ++r) {
      const QModelIndex i = m_proxy->index(r, 0);
      const qint64 id = i.data(IdRole).toLongLong();
      const QString cls = i.data(ClassNameRole).toString();
      const QString name = i.data(Qt::DisplayRole).toString();
      items << tr("#%1%2 · %3 sequences%4")
                   .arg(id)
                   .arg(name == QStringLiteral("#%1").arg(id) ? QString() : QStringLiteral(" ") + name)
                   .arg(i.data(SizeRole).toLongLong())
                   .arg(cls.isEmpty() ? QString() : QStringLiteral(" · ") + cls);
      ids << id;
    }
    bool ok = false;
    const QString chosen = QInputDialog::getItem(this, tr("Move sequences"),
                                                 seqs.size() == 1 ? tr("Move sequence %1 to:").arg(seqs[0]) : tr("Move %1 sequences to:").arg(seqs.size()), items, 0, false, &ok);
    const int at = static_cast<int>(items.indexOf(chosen));
    if (!ok) return;
    if (at <= 0) {
      refuse(tr("No target cluster chosen; nothing was moved."));
      return;
    }
    moveSequences(seqs, ids[at]);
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
  add(QStringLiteral("zoom_in"), tr("Larger tiles"), QKeySequence(QKeySequence::ZoomIn), [this] { zoomTiles(1); });
  add(QStringLiteral("zoom_out"), tr("Smaller tiles (the smallest is a dense overview)"), QKeySequence(QKeySequence::ZoomOut),
      [this] { zoomTiles(-1); });
  add(QStringLiteral("resort"), tr("Re-sort the overview now (the order is kept while you edit)"), QKeySequence(Qt::Key_F5),
      [this] {
        m_proxy->resort();
        const auto sel = selectedClusters();
        if (!sel.empty()) {
          const QModelIndex i = m_proxy->mapFromSource(m_clusters->index(m_clusters->rowOf(sel[0])));
          if (i.isValid()) m_clusterView->scrollTo(i);
        }
        updateProgress();
      });
  add(QStringLiteral("next"), tr("Next cluster not reviewed"), QKeySequence(Qt::Key_Space), [this] { selectNextUnreviewed(); });
  add(QStringLiteral("review_next"), tr("Mark reviewed and go to the next"), QKeySequence(Qt::Key_Return), [this] {
    auto sel = selectedClusters();
    if (!sel.empty()) {
      bool anyUnreviewed = false;
      for (auto id : sel) anyUnreviewed |= !m_clusters->clusterAt(m_clusters->rowOf(id)).reviewed;
      if (anyUnreviewed && toggleReviewedSelected()) {
        // In "Not reviewed" the reviewed cluster left the view and the next one took its place and
        // the selection (applyResult): that one is the next, do not step past it.
        const auto now = selectedClusters();
        if (now.size() == 1 && std::find(sel.begin(), sel.end(), now[0]) == sel.end() &&
            !m_clusters->clusterAt(m_clusters->rowOf(now[0])).reviewed)
          return;
      }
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

// The tile sizes of the overview's zoom, smallest first: the smallest puts about 90 clusters on a
// maximised 1600 x 1000 window (tested), the default is 128.
const int kTileSides[] = {40, 64, 96, 128, 160};

int Workbench::tileSide() const { return m_clusterDelegate ? m_clusterDelegate->mosaicSide() : 128; }

bool Workbench::setTileSide(int side) {
  bool known = false;
  for (int s : kTileSides) known |= s == side;
  if (!known || !m_clusterDelegate) return false;
  m_clusterDelegate->setMosaicSide(side);
  m_clusterView->setGridSize(m_clusterDelegate->tileSize() + QSize(6, 6));
  m_clusterView->doItemsLayout();
  const QModelIndex current = m_clusterView->currentIndex();
  if (current.isValid()) m_clusterView->scrollTo(current);
  QSettings().setValue(QStringLiteral("workbench/tileSide"), side);
  return true;
}

bool Workbench::zoomTiles(int steps) {
  const int n = static_cast<int>(sizeof kTileSides / sizeof *kTileSides);
  int at = 0;
  for (int i = 0; i < n; ++i)
    if (kTileSides[i] == tileSide()) at = i;
  const int to = std::clamp(at + steps, 0, n - 1);
  if (to == at) return false;
  setTileSide(kTileSides[to]);
  Q_EMIT statusMessage(tr("Tiles %1 px (Ctrl+wheel, Ctrl++ and Ctrl+- zoom)").arg(kTileSides[to]));
  return true;
}

void Workbench::restoreLayout() {
  QSettings s;
  // First run (nothing remembered): most of the width to the overview, where the merging happens.
  if (m_splitter && !m_splitter->restoreState(s.value(QStringLiteral("workbench/splitter")).toByteArray()))
    m_splitter->setSizes({600, 280, 120});
  setTileSide(s.value(QStringLiteral("workbench/tileSide"), 128).toInt());
  const int sort = s.value(QStringLiteral("workbench/sort"), 0).toInt();
  if (sort > 0 && sort < ClusterProxyModel::LeastCohesive) setSortMode(sort);
}

void Workbench::saveLayout() {
  if (m_splitter) QSettings().setValue(QStringLiteral("workbench/splitter"), m_splitter->saveState());
}

}  // namespace reef::ui
