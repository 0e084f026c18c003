#include "ui/main_window.h"

#include "ui/project_session.h"

#include <QAction>
#include <QApplication>
#include <QCloseEvent>
#include <QDialog>
#include <QDockWidget>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QInputDialog>
#include <QLabel>
#include <QMenu>
#include <QMenuBar>
#include <QMessageBox>
#include <QScreen>
#include <QSettings>
#include <QStandardItemModel>
#include <QStatusBar>
#include <QTabWidget>
#include <QUndoGroup>
#include <QUndoStack>
#include <QTableView>
#include <QVBoxLayout>

#include "core/project/cluster_service.h"
#include "core/project/demo.h"
#include "core/project/embed_service.h"
#include "core/project/combine.h"
#include "core/project/curation.h"
#include "core/project/export.h"
#include "core/project/import.h"
#include "core/project/label_import.h"
#include "core/project/project.h"
#include "core/project/queries.h"
#include "core/util/job.h"
#include "ui/compute_settings.h"
#include "ui/eval_report.h"
#include "ui/import_labels_dialog.h"
#include "ui/job_panel.h"
#include "ui/job_runner.h"
#include "ui/search_panel.h"
#include "ui/search_tab.h"
#include "ui/train_dialog.h"
#include "ui/workbench.h"

namespace reef::ui {

namespace {
const char* kRecentKey = "recentProjects";
constexpr int kMaxRecent = 10;

QTableView* makeTable(QStandardItemModel* model, QWidget* parent) {
  auto* view = new QTableView(parent);
  view->setModel(model);
  view->setEditTriggers(QAbstractItemView::NoEditTriggers);
  view->setSelectionBehavior(QAbstractItemView::SelectRows);
  view->verticalHeader()->hide();
  view->verticalHeader()->setDefaultSectionSize(view->fontMetrics().height() + 8);
  view->horizontalHeader()->setStretchLastSection(true);
  view->setAlternatingRowColors(true);
  view->setWordWrap(false);
  return view;
}
}  // namespace

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setWindowTitle(tr("ReefSearch Studio"));
  m_runner = new JobRunner(this);

  m_session = new ProjectSession(this);
  m_tabs = new QTabWidget(this);
  m_workbench = new Workbench(m_session, this);
  auto* central = new QWidget(this);
  auto* layout = new QVBoxLayout(central);
  m_header = new QLabel(central);
  m_header->setObjectName(QStringLiteral("projectHeader"));
  m_header->setTextFormat(Qt::RichText);
  m_header->setWordWrap(true);
  m_summary = new QStandardItemModel(0, 2, this);
  m_summary->setHorizontalHeaderLabels({tr("What the project holds"), tr("Count")});
  m_summaryView = makeTable(m_summary, central);
  m_summaryView->horizontalHeader()->setSectionResizeMode(0, QHeaderView::ResizeToContents);
  m_summaryView->setMaximumWidth(420);
  m_sources = new QStandardItemModel(0, 6, this);
  m_sources->setHorizontalHeaderLabels(
      {tr("Source"), tr("Kind"), tr("Size"), tr("fps"), tr("Frames read"), tr("Sequences")});
  m_sourcesView = makeTable(m_sources, central);
  m_sourcesView->horizontalHeader()->setStretchLastSection(false);
  m_sourcesView->horizontalHeader()->setSectionResizeMode(0, QHeaderView::Stretch);
  m_sourcesView->setTextElideMode(Qt::ElideMiddle);
  auto* columns = new QHBoxLayout;
  auto* left = new QVBoxLayout;
  left->addWidget(new QLabel(tr("<b>Summary</b>"), central));
  left->addWidget(m_summaryView);
  auto* right = new QVBoxLayout;
  right->addWidget(new QLabel(tr("<b>Sources</b>"), central));
  right->addWidget(m_sourcesView);
  columns->addLayout(left, 2);
  columns->addLayout(right, 3);
  layout->addWidget(m_header);
  layout->addLayout(columns, 1);
  m_tabs->addTab(central, tr("&Overview"));
  m_tabs->addTab(m_workbench, tr("&Merge workbench"));
  m_searchTab = new SearchTab(m_session, this);
  m_tabs->addTab(m_searchTab, tr("&Search preview"));
  connect(m_searchTab, &SearchTab::statusMessage, this, [this](const QString& m) { statusBar()->showMessage(m, 8000); });
  connect(m_workbench, &Workbench::exemplarsRequested, this, [this](const QVector<qint64>& seqs, bool negative, bool all) {
    m_searchTab->panel()->addSequences(seqs, negative, all);
  });
  // The workbench and the search tab follow m_session (the project's one connection and its
  // undo stacks); the overview follows its external changes (the CLI, another window).
  connect(m_session, &ProjectSession::changedExternally, this, [this] { refresh(); });
  connect(m_workbench, &Workbench::patchExemplarRequested, this,
          [this](qint64 patch, bool negative) { m_searchTab->panel()->addPatch(patch, negative); });
  setCentralWidget(m_tabs);
  connect(m_workbench, &Workbench::errorOccurred, this, [this](const QString& m) { showError(tr("Edit failed"), m); });
  connect(m_workbench, &Workbench::statusMessage, this, [this](const QString& m) { statusBar()->showMessage(m, 6000); });

  m_jobPanel = new JobPanel(m_runner, this);
  connect(m_session, &ProjectSession::opened, m_jobPanel, [this] { m_jobPanel->projectOpened(m_session->path()); });
  auto* dock = new QDockWidget(tr("Jobs"), this);
  dock->setObjectName(QStringLiteral("jobsDock"));
  dock->setWidget(m_jobPanel);
  dock->setFeatures(QDockWidget::DockWidgetMovable | QDockWidget::DockWidgetFloatable);
  addDockWidget(Qt::BottomDockWidgetArea, dock);

  buildActions();
  buildMenus();
  connect(m_runner, &JobRunner::started, this, [this](const QString& title) { m_session->setRunningJob(title); });
  connect(m_runner, &JobRunner::finished, this, [this](bool ok, bool, const QString& message) {
    updateActions();
    if (!m_session->checkNow()) refresh();  // what the job wrote reaches every view (refresh included)
    m_session->setRunningJob(QString());  // its last commit was seen just now, as the job's
    m_searchTab->preview()->refreshSources();
    if (!ok && !message.isEmpty()) showError(tr("Job failed"), message);
  });

  QSettings settings;
  restoreGeometry(settings.value(QStringLiteral("geometry")).toByteArray());
  restoreState(settings.value(QStringLiteral("windowState")).toByteArray());
  m_workbench->restoreLayout();
  m_searchTab->restoreLayout();
  if (!settings.contains(QStringLiteral("geometry"))) {
    // First run: most of the screen (at 1000 x 720 the overview showed 6 clusters), placed by the
    // window manager; 1000 x 720 where no screen is known.
    const QScreen* screen = QGuiApplication::primaryScreen();
    const QRect avail = screen ? screen->availableGeometry() : QRect();
    if (avail.width() >= 1000 && avail.height() >= 720) {
      resize(avail.width() * 9 / 10, avail.height() * 9 / 10);
    } else {
      resize(1000, 720);
    }
  }
  refresh();
  updateActions();
}

MainWindow::~MainWindow() {
  // The children are deleted after this body (by ~QWidget), and the workbench's last signals (it
  // closes its project) must not reach this window any more.
  if (m_workbench) m_workbench->disconnect(this);
  if (m_searchTab) m_searchTab->disconnect(this);
  // The session must outlive the widgets that follow it, and it is an older child than they are.
  m_session->close();
  delete m_tabs;
  m_tabs = nullptr;
  m_workbench = nullptr;
  m_searchTab = nullptr;
}

void MainWindow::buildActions() {
  m_newAction = new QAction(tr("&New Project..."), this);
  m_newAction->setShortcut(QKeySequence::New);
  connect(m_newAction, &QAction::triggered, this, [this] {
    QString path = QFileDialog::getSaveFileName(this, tr("New project"), QString(), tr("ReefSearch projects (*.reef)"));
    if (path.isEmpty()) return;
    if (!path.endsWith(QStringLiteral(".reef"))) path += QStringLiteral(".reef");
    createProject(path);
  });
  m_openAction = new QAction(tr("&Open Project..."), this);
  m_openAction->setShortcut(QKeySequence::Open);
  connect(m_openAction, &QAction::triggered, this, [this] {
    QString path = QFileDialog::getOpenFileName(this, tr("Open project"), QString(), tr("ReefSearch projects (*.reef);;All files (*)"));
    if (!path.isEmpty()) openProject(path);
  });
  m_importVideoAction = new QAction(tr("Import &Video..."), this);
  m_importVideoAction->setShortcut(QKeySequence(tr("Ctrl+I")));
  connect(m_importVideoAction, &QAction::triggered, this, [this] {
    QStringList files = QFileDialog::getOpenFileNames(this, tr("Import videos"), QString(),
                                                      tr("Videos (*.mp4 *.avi *.mov *.mkv *.MP4 *.AVI *.MOV *.MKV);;All files (*)"));
    if (!files.isEmpty()) importSources(files);
  });
  m_importLabelsAction = new QAction(tr("Import &Labelled Patches..."), this);
  m_importLabelsAction->setStatusTip(tr("Labels you already have: an ImageFolder or a CoralNet annotation export"));
  connect(m_importLabelsAction, &QAction::triggered, this, [this] {
    ImportLabelsDialog dialog(this);
    dialog.setOptions(m_lastLabelImport);  // the last one's fields: a refused import is corrected, not retyped
    if (dialog.exec() == QDialog::Accepted) {
      m_lastLabelImport = dialog.options();
      importLabels(m_lastLabelImport);
    }
  });
  m_importFolderAction = new QAction(tr("Import Image &Folder..."), this);
  m_importFolderAction->setShortcut(QKeySequence(tr("Ctrl+Shift+I")));
  connect(m_importFolderAction, &QAction::triggered, this, [this] {
    QString dir = QFileDialog::getExistingDirectory(this, tr("Import an image folder"));
    if (!dir.isEmpty()) importSources({dir});
  });
  m_demoAction = new QAction(tr("Build &Demo Project"), this);
  connect(m_demoAction, &QAction::triggered, this, [this] {
    QString dir = QFileDialog::getExistingDirectory(this, tr("Folder for the demo project"));
    if (!dir.isEmpty()) buildDemo(dir, false);
  });
  m_embedAction = new QAction(tr("&Embed sequences (classic colour and texture)"), this);
  connect(m_embedAction, &QAction::triggered, this, [this] { embedSequences(QStringLiteral("classic")); });
  m_embedResnetAction = new QAction(tr("Embed sequences (ResNet18 conv5, weights file)..."), this);
  connect(m_embedResnetAction, &QAction::triggered, this, [this] {
    QString w = QFileDialog::getOpenFileName(this, tr("ResNet18 weights (cancel for random initialisation)"), QString(),
                                             tr("Weights (*.pth *.safetensors)"));
    embedSequences(QStringLiteral("resnet18"), w.isEmpty() ? QStringLiteral("random") : w);
  });
  m_clusterAction = new QAction(tr("&Cluster (Ward)..."), this);
  m_clusterAction->setShortcut(QKeySequence(tr("Ctrl+K")));
  connect(m_clusterAction, &QAction::triggered, this, [this] {
    if (!m_session->isOpen()) return;
    // The sequences that `cluster` clusters: those embedded by the newest model.
    std::int64_t n = 0;
    try {
      n = clusteringInput(*m_session->project()).sequences;
    } catch (const std::exception&) {
    }
    bool ok = false;
    int k = QInputDialog::getInt(this, tr("Over-cluster"), tr("Number of clusters (%1 embedded sequences):").arg(n),
                                 defaultClusterCount(std::max<std::int64_t>(n, 2)), 2, 100000, 1, &ok);
    if (ok) clusterSequences(k);
  });
  m_exportAction = new QAction(tr("&Export Labels..."), this);
  m_exportAction->setShortcut(QKeySequence(tr("Ctrl+E")));
  connect(m_exportAction, &QAction::triggered, this, [this] {
    if (!m_session->isOpen()) return;
    bool ok = false;
    const QStringList formats = {tr("csv: one row per patch"), tr("coco: COCO detection JSON"),
                                 tr("imagefolder: <class>/<patch> images"), tr("coralnet: CoralNet annotations CSV"),
                                 tr("viame: VIAME CSV tracks for DIVE"), tr("biigle: BIIGLE annotation CSV report")};
    QString choice = QInputDialog::getItem(this, tr("Export labels"), tr("Format:"), formats, 0, false, &ok);
    if (!ok) return;
    const QString fmt = choice.section(QLatin1Char(':'), 0, 0);
    QString out = fmt == QLatin1String("imagefolder")
                      ? QFileDialog::getExistingDirectory(this, tr("Empty folder for the ImageFolder tree"))
                      : QFileDialog::getSaveFileName(this, tr("Export to"), QString(),
                                                     fmt == QLatin1String("coco") ? tr("COCO JSON (*.json)") : tr("CSV (*.csv)"));
    if (out.isEmpty()) return;
    ExportOptions options;
    if (fmt == QLatin1String("coralnet")) {
      options.withSuggestions =
          QMessageBox::question(this, tr("CoralNet export"),
                                tr("Add the operator's five most likely classes for every point (Machine suggestion "
                                   "and confidence columns)?")) == QMessageBox::Yes;
      if (QMessageBox::question(this, tr("CoralNet export"),
                                tr("Also write every frame the CSV names as an image, so that the folder can be "
                                   "uploaded to CoralNet with it?")) == QMessageBox::Yes) {
        options.framesDir = QFileDialog::getExistingDirectory(this, tr("New or empty folder for the frames")).toStdString();
        if (options.framesDir.empty()) return;
      }
    }
    exportLabels(fmt, out, options);
  });
  m_quitAction = new QAction(tr("&Quit"), this);
  m_quitAction->setShortcut(QKeySequence::Quit);
  connect(m_quitAction, &QAction::triggered, this, &QWidget::close);
}

void MainWindow::buildMenus() {
  QMenu* file = menuBar()->addMenu(tr("&File"));
  file->addAction(m_newAction);
  file->addAction(m_openAction);
  m_recentMenu = file->addMenu(tr("Open &Recent"));
  file->addSeparator();
  file->addAction(m_importVideoAction);
  file->addAction(m_importFolderAction);
  file->addAction(m_importLabelsAction);
  file->addSeparator();
  file->addAction(m_exportAction);
  file->addSeparator();
  file->addAction(m_demoAction);
  QMenu* pipeline = menuBar()->addMenu(tr("&Pipeline"));
  pipeline->addAction(m_importVideoAction);
  pipeline->addAction(m_importFolderAction);
  pipeline->addAction(tr("Import &Shards..."), this, [this] {
    const QStringList files = QFileDialog::getOpenFileNames(this, tr("Shard projects to add (one per video, tracked elsewhere)"),
                                                            QString(), tr("ReefSearch projects (*.reef)"));
    if (!files.isEmpty()) importShards(files);
  })->setStatusTip(tr("Add the sources, sequences, patches and embeddings of other projects (reefsearch combine)"));
  pipeline->addSeparator();
  pipeline->addAction(m_embedAction);
  pipeline->addAction(m_embedResnetAction);
  pipeline->addAction(m_clusterAction);
  QAction* train = pipeline->addAction(tr("&Train..."), this, [this] {
    // Triplet fine-tuning of a descriptor as a job on the shared runner (ui/train_dialog.h).
    if (!m_session->isOpen()) return showError(tr("No project"), tr("Open or create a project first."));
    auto* dialog = new TrainDialog(m_runner, m_session, this);
    dialog->setAttribute(Qt::WA_DeleteOnClose);
    connect(dialog, &TrainDialog::searchWithModel, this, [this](const QString& name) { searchWithModel(name); });
    dialog->show();
  });
  train->setObjectName(QStringLiteral("train"));
  file->addSeparator();
  file->addAction(m_quitAction);
  QMenu* edit = menuBar()->addMenu(tr("&Edit"));
  QMenu* curate = menuBar()->addMenu(tr("&Curate"));
  // Edit > Undo / Redo follow the tab shown (Tiled's undo group): the workbench's edits there, the
  // exemplar edits in the search tab. The keys themselves belong to each tab's own actions; the
  // menu's shortcuts only show them (WidgetShortcut: they act while the menu has the focus).
  m_undoGroup = new QUndoGroup(this);
  m_undoGroup->addStack(m_workbench->undoStack());
  m_undoGroup->addStack(m_searchTab->panel()->undoStack());
  m_undoGroup->setActiveStack(m_tabs->currentWidget() == m_workbench ? m_workbench->undoStack() : nullptr);
  connect(m_tabs, &QTabWidget::currentChanged, this, [this] {
    QWidget* shown = m_tabs->currentWidget();
    m_undoGroup->setActiveStack(shown == m_searchTab   ? m_searchTab->panel()->undoStack()
                                : shown == m_workbench ? m_workbench->undoStack()
                                                       : nullptr);  // the overview has no edits
  });
  QAction* undo = m_undoGroup->createUndoAction(edit, tr("&Undo"));
  undo->setObjectName(QStringLiteral("editUndo"));
  undo->setShortcut(QKeySequence::Undo);
  QAction* redo = m_undoGroup->createRedoAction(edit, tr("&Redo"));
  redo->setObjectName(QStringLiteral("editRedo"));
  redo->setShortcut(QKeySequence(tr("Ctrl+Shift+Z")));
  for (QAction* a : {undo, redo}) {
    a->setShortcutContext(Qt::WidgetShortcut);
    edit->addAction(a);
  }
  for (QAction* a : m_workbench->actionList()) {
    const QString id = a->objectName();
    if (id == QLatin1String("find")) edit->addAction(a);
    else if (id != QLatin1String("undo") && id != QLatin1String("redo") && id != QLatin1String("help")) curate->addAction(a);
  }
  QMenu* tools = menuBar()->addMenu(tr("&Tools"));
  QAction* evaluate = tools->addAction(tr("&Evaluate..."), this, [this] {
    // The paper's classification table on a folder of labelled patches (ui/eval_report.h).
    auto* dialog = new QDialog(this);
    dialog->setObjectName(QStringLiteral("evalDialog"));
    dialog->setAttribute(Qt::WA_DeleteOnClose);
    dialog->setWindowTitle(tr("Evaluate a descriptor"));
    auto* report = new EvalReport(m_runner, dialog);
    report->setProjectPath(m_projectPath);
    auto* layout = new QVBoxLayout(dialog);
    layout->addWidget(report);
    dialog->resize(960, 760);
    dialog->show();
  });
  evaluate->setObjectName(QStringLiteral("evaluate"));
  addPrecisionChoices(tools->addMenu(tr("ResNet18 &precision")));
  QMenu* help = menuBar()->addMenu(tr("&Help"));
  help->addAction(m_workbench->action(QStringLiteral("help")));
  help->addAction(tr("&About ReefSearch"), this, [this] {
    auto* box = new QMessageBox(QMessageBox::Information, tr("About ReefSearch"),
                                tr("<b>ReefSearch Studio 0.1.0</b><p>Turns unlabelled reef video into a visual "
                                   "similarity operator for an underwater robot, following Koreitem et al., "
                                   "<i>One-Shot Informed Robotic Visual Search in the Wild</i>.</p>"),
                                QMessageBox::Ok, this);
    box->setAttribute(Qt::WA_DeleteOnClose);
    box->open();
  });
  updateRecentMenu();
}

QStringList MainWindow::recentProjects() { return QSettings().value(kRecentKey).toStringList(); }

void MainWindow::addRecent(const QString& path) {
  QString abs = QFileInfo(path).absoluteFilePath();
  QStringList list = recentProjects();
  list.removeAll(abs);
  list.prepend(abs);
  while (list.size() > kMaxRecent) list.removeLast();
  QSettings().setValue(kRecentKey, list);
  updateRecentMenu();
}

void MainWindow::updateRecentMenu() {
  m_recentMenu->clear();
  const QStringList list = recentProjects();
  for (const QString& path : list) {
    QAction* a = m_recentMenu->addAction(QFileInfo(path).fileName() + QStringLiteral("  —  ") + path);
    connect(a, &QAction::triggered, this, [this, path] { openProject(path); });
  }
  m_recentMenu->setEnabled(!list.isEmpty());
}

void MainWindow::showError(const QString& title, const QString& message) {
  m_lastError = message;
  statusBar()->showMessage(message, 15000);
  // Non-blocking: a modal exec() would freeze jobs' progress and headless tests.
  auto* box = new QMessageBox(QMessageBox::Warning, title, message, QMessageBox::Ok, this);
  box->setAttribute(Qt::WA_DeleteOnClose);
  box->open();
}

bool MainWindow::openProject(const QString& path) {
  if (!m_session->open(path)) {  // the workbench and the search tab follow the session
    showError(tr("Cannot open project"), m_session->lastError());
    return false;
  }
  m_projectPath = m_session->path();
  addRecent(m_projectPath);
  try {
    m_clusteringsSeen = m_session->project()->info().clusterings;
  } catch (const std::exception&) {
    m_clusteringsSeen = -1;
  }
  if (m_workbench->hasClustering()) m_tabs->setCurrentWidget(m_workbench);
  setWindowTitle(tr("%1 — ReefSearch Studio").arg(QFileInfo(m_projectPath).fileName()));
  refresh();
  updateActions();
  statusBar()->showMessage(tr("Opened %1").arg(m_projectPath), 5000);
  Q_EMIT projectOpened(m_projectPath);
  return true;
}

bool MainWindow::createProject(const QString& path) {
  try {
    Project::create(path.toStdString());
  } catch (const std::exception& e) {
    showError(tr("Cannot create project"), QString::fromUtf8(e.what()));
    return false;
  }
  return openProject(path);
}

void MainWindow::buildDemo(const QString& dir, bool rebuild) {
  auto result = std::make_shared<DemoResult>();
  std::string d = dir.toStdString();
  bool started = m_runner->start(tr("Building the demo project"), [d, rebuild, result](JobContext& ctx) {
    DemoOptions o;
    o.rebuild = rebuild;
    *result = reef::buildDemo(d, o, ctx);
  });
  if (!started) {
    showError(tr("Busy"), tr("Another job is running; wait for it or cancel it first."));
    return;
  }
  updateActions();
  auto* conn = new QMetaObject::Connection;
  *conn = connect(m_runner, &JobRunner::finished, this, [this, result, conn](bool ok, bool, const QString&) {
    disconnect(*conn);
    delete conn;
    if (ok) openProject(QString::fromStdString(result->projectPath));
  });
}

void MainWindow::importSources(const QStringList& paths) {
  if (!m_session->isOpen()) {
    showError(tr("No project"), tr("Open or create a project first."));
    return;
  }
  std::string project = m_projectPath.toStdString();
  std::vector<std::string> sources;
  for (const QString& p : paths) sources.push_back(p.toStdString());
  bool started = m_runner->start(tr("Importing %n source(s)", nullptr, paths.size()), [project, sources](JobContext& ctx) {
    // The job opens its own connection; each source is one transaction.
    auto p = Project::open(project, OpenMode::ReadWrite);
    ImportOptions options;
    std::string failures;
    for (const auto& s : sources) {
      try {
        runRecordedJob(*p, "track", options.toJson().set("source", s), [&] {
          ImportReport r = importSource(*p, s, options, ctx);
          if (!r.skipped)
            ctx.note(r.path + ": " + std::to_string(r.stats.sequences) + " sequences, " +
                     std::to_string(r.stats.randomSequences) + " random patches, " +
                     std::to_string(r.stats.patches) + " patches");
        });
      } catch (const Cancelled&) {
        throw;
      } catch (const std::exception& e) {
        ctx.note(std::string("error: ") + e.what());
        failures += std::string(failures.empty() ? "" : "\n") + e.what();
      }
    }
    if (!failures.empty()) throw Error(failures);
  });
  if (!started) showError(tr("Busy"), tr("Another job is running; wait for it or cancel it first."));
  updateActions();
}

void MainWindow::importShards(const QStringList& paths) {
  if (!m_session->isOpen()) {
    showError(tr("No project"), tr("Open or create a project first."));
    return;
  }
  const std::string project = m_projectPath.toStdString();
  std::vector<std::string> shards;
  for (const QString& p : paths) shards.push_back(p.toStdString());
  bool started = m_runner->start(tr("Importing %1 shard project(s)").arg(paths.size()), [project, shards](JobContext& ctx) {
    auto p = Project::open(project, OpenMode::ReadWrite);
    const CombineReport r = reef::importShards(*p, shards, CombineOptions{}, ctx);
    ctx.note("added " + std::to_string(shards.size()) + " shards: now " + std::to_string(r.sources) + " sources, " +
             std::to_string(r.sequences) + " sequences, " + std::to_string(r.embeddings) + " embeddings (" +
             std::to_string(r.modelsReused) + " shard models recognised)");
  });
  if (!started) showError(tr("Busy"), tr("Another job is running; wait for it or cancel it first."));
  updateActions();
}

void MainWindow::importLabels(const LabelImportOptions& options) {
  if (!m_session->isOpen()) {
    showError(tr("No project"), tr("Open or create a project first."));
    return;
  }
  const std::string project = m_projectPath.toStdString();
  bool started = m_runner->start(tr("Importing labelled patches"), [project, options](JobContext& ctx) {
    auto p = Project::open(project, OpenMode::ReadWrite);
    runRecordedJob(*p, "import", options.toJson(), [&] {
      const LabelImportReport r = importLabelledPatches(*p, options, ctx);
      std::string classes;
      for (const auto& [name, n] : r.perClass) classes += (classes.empty() ? "" : ", ") + name + " " + std::to_string(n);
      ctx.note("imported " + std::to_string(r.patches) + " labelled patches (" + classes + ")" +
               (r.skippedBorder ? "; skipped " + std::to_string(r.skippedBorder) + " points near the border" : std::string()) +
               (r.padded ? "; padded " + std::to_string(r.padded) + " at the border" : std::string()));
    });
  });
  if (!started) showError(tr("Busy"), tr("Another job is running; wait for it or cancel it first."));
  updateActions();
}

void MainWindow::embedSequences(const QString& backend, const QString& weights) {
  if (!m_session->isOpen()) {
    showError(tr("No project"), tr("Open or create a project first."));
    return;
  }
  std::string project = m_projectPath.toStdString(), b = backend.toStdString(), w = weights.toStdString();
  const std::string precision = precisionSetting();
  bool started = m_runner->start(tr("Embedding sequences (%1)").arg(backend), [project, b, w, precision](JobContext& ctx) {
    auto p = Project::open(project, OpenMode::ReadWrite);
    EmbedOptions o;
    o.backend.backend = b;
    o.backend.weights = w;
    o.backend.precision = precision;
    runRecordedJob(*p, "embed", o.toJson(), [&] {
      EmbedReport r = reef::embedSequences(*p, o, ctx);
      ctx.note("embedded " + std::to_string(r.embedded) + " sequences with " + r.modelName +
               (r.warning.empty() ? "" : " (" + r.warning + ")"));
    });
  });
  if (!started) showError(tr("Busy"), tr("Another job is running; wait for it or cancel it first."));
  updateActions();
}

void MainWindow::exportLabels(const QString& format, const QString& out, const ExportOptions& options) {
  if (!m_session->isOpen()) return;
  std::string project = m_projectPath.toStdString(), f = format.toStdString(), o = out.toStdString();
  bool started = m_runner->start(tr("Exporting labels (%1)").arg(format), [project, f, o, options](JobContext& ctx) {
    auto p = Project::open(project, OpenMode::ReadOnly);
    ExportReport r = reef::exportLabels(*p, parseExportFormat(f), o, options, ctx);
    std::string files;
    for (const auto& file : r.files) files += (files.empty() ? "" : ", ") + file;
    ctx.note("exported " + std::to_string(r.patches) + " patches of " + std::to_string(r.sequences) + " sequences (" +
             std::to_string(r.classes) + " classes) to " + files +
             (r.framesWritten ? ", " + std::to_string(r.framesWritten) + " frames to " + options.framesDir : std::string()) +
             (r.noFrames ? "; " + std::to_string(r.noFrames) + " imported ImageFolder patches left out (no frame)" : std::string()));
  });
  if (!started) showError(tr("Busy"), tr("Another job is running; wait for it or cancel it first."));
  updateActions();
}

void MainWindow::clusterSequences(int k) {
  if (!m_session->isOpen()) {
    showError(tr("No project"), tr("Open or create a project first."));
    return;
  }
  std::string project = m_projectPath.toStdString();
  bool started = m_runner->start(tr("Clustering (Ward, %1 clusters)").arg(k), [project, k](JobContext& ctx) {
    auto p = Project::open(project, OpenMode::ReadWrite);
    ClusterOptions o;
    o.clusters = k;
    runRecordedJob(*p, "cluster", o.toJson(), [&] {
      ClusterReport r = clusterProject(*p, o, ctx);
      ctx.note("clustered " + std::to_string(r.sequences) + " sequences into " + std::to_string(r.clusters) +
               " clusters in " + std::to_string(static_cast<int>(r.seconds)) + " s");
    });
  });
  if (!started) showError(tr("Busy"), tr("Another job is running; wait for it or cancel it first."));
  updateActions();
}

void MainWindow::refresh() {
  m_summary->removeRows(0, m_summary->rowCount());
  m_sources->removeRows(0, m_sources->rowCount());
  if (!m_session->isOpen()) {
    m_header->setText(tr("<h2>No project open</h2><p>Create a project (Ctrl+N), open one (Ctrl+O), or build the "
                         "demo project from the File menu.</p>"));
    return;
  }
  try {
    ProjectInfo i = m_session->project()->info();
    if (m_clusteringsSeen >= 0 && i.clusterings != m_clusteringsSeen) {
      m_clusteringsSeen = i.clusterings;  // a job made a new clustering: curate that one
      const bool shown = m_workbench->curation() && m_workbench->curation()->clusteringId() == i.currentClustering;
      if (!shown) m_workbench->loadClustering();  // (the workbench may have followed the session already)
    }
    m_header->setText(tr("<h2>%1</h2><p>%2 — project version %3</p>")
                          .arg(QFileInfo(m_projectPath).fileName().toHtmlEscaped(), m_projectPath.toHtmlEscaped())
                          .arg(i.schemaVersion));
    const std::pair<QString, std::int64_t> rows[] = {
        {tr("Sources"), i.sources},         {tr("Frames read"), i.frames},
        {tr("Sequences"), i.sequences},     {tr("  tracked"), i.trackedSequences},
        {tr("  random"), i.randomSequences}, {tr("  imported with labels"), i.importedSequences},
        {tr("Patches"), i.patches},
        {tr("Embeddings"), i.embeddings},   {tr("Models"), i.models},
        {tr("Clusterings"), i.clusterings}, {tr("Clusters"), i.clusters},
        {tr("Classes"), i.classes},         {tr("Exemplars"), i.exemplars},
        {tr("Journal entries"), i.journal}, {tr("Jobs run"), i.jobs},
    };
    for (const auto& [name, count] : rows) {
      auto* value = new QStandardItem(QString::number(count));
      value->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
      m_summary->appendRow({new QStandardItem(name), value});
    }
    for (const SourceRow& s : listSources(*m_session->project())) {
      QList<QStandardItem*> row;
      row << new QStandardItem(QString::fromStdString(s.path));
      // Labelled sequences of File > Import labelled patches: the import's kind (its size is the
      // largest patch's); a source without a frame rate (an image folder, an import) shows "-".
      const QString kind = s.import == "coralnet"      ? tr("CoralNet points import")
                           : s.import == "imagefolder" ? tr("ImageFolder import")
                           : s.import == "viame"       ? tr("VIAME import")
                           : s.import == "biigle"      ? tr("BIIGLE import")
                           : !s.import.empty()         ? QString::fromStdString(s.import + " import")
                                                       : QString::fromStdString(s.kind);
      row << new QStandardItem(kind);
      row << new QStandardItem(s.width > 0 ? QStringLiteral("%1x%2").arg(s.width).arg(s.height) : QStringLiteral("-"));
      row << new QStandardItem(s.fps > 0 ? QString::number(s.fps, 'g', 4) : QStringLiteral("-"));
      row << new QStandardItem(QString::number(s.framesRead));
      row << new QStandardItem(QString::number(s.sequences));
      m_sources->appendRow(row);
    }
    for (int c = 1; c < m_sources->columnCount(); ++c) m_sourcesView->resizeColumnToContents(c);
  } catch (const std::exception& e) {
    m_header->setText(tr("<h2>Cannot read the project</h2><p>%1</p>").arg(QString::fromUtf8(e.what()).toHtmlEscaped()));
  }
}

void MainWindow::showWorkbench(bool on) { m_tabs->setCurrentIndex(on ? 1 : 0); }

void MainWindow::showSearch() { m_tabs->setCurrentWidget(m_searchTab); }

bool MainWindow::searchWithModel(const QString& model) {
  SearchPanel* panel = m_searchTab->panel();
  // Another program's change first (its reload is the panel's too), else a reload for the list of
  // models with the one just stored.
  if (!m_session->checkNow()) panel->reload();
  if (QString::fromStdString(panel->settings().model) == model) {
    showSearch();
    statusBar()->showMessage(tr("Search '%1' already searches with %2.").arg(panel->search(), model), 15000);
    return true;
  }
  if (!panel->setModelName(model)) {
    statusBar()->showMessage(tr("Search '%1' cannot use %2: %3").arg(panel->search(), model, panel->lastError()), 15000);
    return false;
  }
  showSearch();
  statusBar()->showMessage(tr("Search '%1' now searches with %2 (Edit > Undo takes it back).").arg(panel->search(), model),
                           15000);
  return true;
}

void MainWindow::updateActions() {
  bool busy = m_runner->isRunning();
  m_importVideoAction->setEnabled(m_session->isOpen() && !busy);
  m_importFolderAction->setEnabled(m_session->isOpen() && !busy);
  m_importLabelsAction->setEnabled(m_session->isOpen() && !busy);
  m_demoAction->setEnabled(!busy);
  m_embedAction->setEnabled(m_session->isOpen() && !busy);
  m_embedResnetAction->setEnabled(m_session->isOpen() && !busy);
  m_clusterAction->setEnabled(m_session->isOpen() && !busy);
  m_exportAction->setEnabled(m_session->isOpen() && !busy);
}

void MainWindow::closeEvent(QCloseEvent* event) {
  m_searchTab->saveLayout();
  m_workbench->saveLayout();
  m_session->close();
  if (m_runner->isRunning()) {
    m_runner->cancel();
    m_runner->wait();
  }
  QSettings settings;
  settings.setValue(QStringLiteral("geometry"), saveGeometry());
  settings.setValue(QStringLiteral("windowState"), saveState());
  event->accept();
}

}  // namespace reef::ui
