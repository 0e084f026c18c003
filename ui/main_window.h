#pragma once
// The main window of ReefSearch Studio: open/create a project, recent projects, a summary of what
// the project holds, importing sources, and the job panel. Keeps no project connection on worker
// threads: every job opens its own.

#include <QMainWindow>
#include <QString>

#include <memory>

#include "core/project/export.h"
#include "core/project/label_import.h"

class QAction;
class QLabel;
class QMenu;
class QTableView;
class QUndoGroup;
class QStandardItemModel;

namespace reef {
class Project;
struct LabelImportOptions;
}

namespace reef::ui {

class JobRunner;
class JobPanel;
class Workbench;
class SearchTab;
class ProjectSession;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  // Opens a project (read-write); on failure shows the reason and keeps the current one.
  bool openProject(const QString& path);
  // Creates a new project file and opens it.
  bool createProject(const QString& path);
  // Builds (or reuses) the demo project in `dir` on a worker thread, then opens it.
  void buildDemo(const QString& dir, bool rebuild);
  // Imports sources (videos or image folders) on a worker thread.
  void importSources(const QStringList& paths);
  // Adds shard projects (core/project/combine.h) to the open one in one transaction, on a worker thread.
  void importShards(const QStringList& paths);
  // Imports labels (an ImageFolder, a CoralNet export, VIAME tracks, a BIIGLE report) on a worker thread.
  void importLabels(const LabelImportOptions& options);
  // Embeds the sequences that lack an embedding ("classic" or "resnet18"), on a worker thread.
  void embedSequences(const QString& backend, const QString& weights = QString());
  // Ward over-clustering into k clusters (0 = the default count), on a worker thread.
  void clusterSequences(int k);
  // Exports the labels ("csv", "coco", "imagefolder", "coralnet", "viame", "biigle") on a worker thread.
  void exportLabels(const QString& format, const QString& out, const ExportOptions& options = {});

  QString projectPath() const { return m_projectPath; }
  ProjectSession* session() const { return m_session; }
  // The last error shown to the user (for tests; empty when none).
  QString lastError() const { return m_lastError; }
  JobRunner* jobRunner() const { return m_runner; }
  JobPanel* jobPanel() const { return m_jobPanel; }
  QStandardItemModel* summaryModel() const { return m_summary; }
  Workbench* workbench() const { return m_workbench; }
  // Shows the merge workbench tab (true) or the overview (false).
  void showWorkbench(bool on);
  // The search tab: exemplars of a search and the live heatmap preview.
  SearchTab* searchTab() const { return m_searchTab; }
  void showSearch();
  // Makes `model` the shown search's model (one undoable settings edit in the search tab) and shows
  // the tab. False, with the reason in the status bar, when the search cannot use it.
  bool searchWithModel(const QString& model);
  QStandardItemModel* sourcesModel() const { return m_sources; }
  // Re-reads the project's counts and sources.
  void refresh();

  // Recent projects as kept in QSettings (most recent first, at most 10).
  static QStringList recentProjects();

 Q_SIGNALS:
  void projectOpened(const QString& path);

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  void buildActions();
  void buildMenus();
  void updateRecentMenu();
  void addRecent(const QString& path);
  void showError(const QString& title, const QString& message);
  void updateActions();

  ProjectSession* m_session;  // the open project: its connection, undo stacks, change detection
  QString m_projectPath;
  QString m_lastError;
  LabelImportOptions m_lastLabelImport;  // the fields the import dialog reopens with
  JobRunner* m_runner;
  JobPanel* m_jobPanel;
  QStandardItemModel* m_summary;
  QStandardItemModel* m_sources;
  QLabel* m_header;
  Workbench* m_workbench;
  SearchTab* m_searchTab;
  QUndoGroup* m_undoGroup = nullptr;  // Edit > Undo / Redo: the shown tab's stack
  class QTabWidget* m_tabs;
  std::int64_t m_clusteringsSeen = -1;
  QTableView* m_summaryView;
  QTableView* m_sourcesView;
  QMenu* m_recentMenu = nullptr;
  QAction* m_newAction = nullptr;
  QAction* m_openAction = nullptr;
  QAction* m_importVideoAction = nullptr;
  QAction* m_importFolderAction = nullptr;
  QAction* m_importLabelsAction = nullptr;
  QAction* m_demoAction = nullptr;
  QAction* m_embedAction = nullptr;
  QAction* m_embedResnetAction = nullptr;
  QAction* m_clusterAction = nullptr;
  QAction* m_exportAction = nullptr;
  QAction* m_quitAction = nullptr;
};

}  // namespace reef::ui
