#pragma once
// The merge workbench: every cluster of the current clustering as a tile (overview), the sequences
// of the selected clusters as filmstrips (detail), the classes with their keys, and the edits
// (merge, split, move, discard, classes, reviewed, "not the same") as QUndoCommands over the
// project's Curation service. Keyboard first: every action has a shortcut (see actionList()).

#include <QElapsedTimer>
#include <QHash>
#include <QImage>
#include <QString>
#include <QSet>
#include <QVector>
#include <QWidget>

#include <memory>

class QAction;
class QLabel;
class QLineEdit;
class QComboBox;
class QListView;
class QListWidget;
class QSortFilterProxyModel;
class QSplitter;
class QStackedWidget;
class QUndoStack;

namespace reef {
class Project;
class Curation;
class Assistant;
struct EditResult;
}  // namespace reef

namespace reef::ui {

class ClusterListModel;
class SequenceListModel;
class ThumbnailLoader;
class MessageBanner;
class ProjectSession;
class SequenceDelegate;
class ClusterProxyModel;
class ClusterDelegate;

struct SessionProgress {
  int clusters = 0, reviewed = 0, classes = 0, junk = 0;
  qint64 sequences = 0, covered = 0;  // sequences in clusters that have a class
  qint64 secondsSpent = 0;            // with this project open in the studio, all sessions
};

class Workbench : public QWidget {
  Q_OBJECT
 public:
  // Follows `session` (the window's open project, which must outlive the workbench): when it opens
  // a project, the workbench shows its current clustering, or says in place of the views why there
  // is none; its edits go on the session's curation undo stack.
  explicit Workbench(ProjectSession* session, QWidget* parent = nullptr);
  ~Workbench() override;

  bool hasClustering() const { return m_curation != nullptr; }
  ProjectSession* session() const { return m_session; }

  // The overview's tile size (the mosaic's side: 40, 64, 96, 128 or 160 px) and its zoom by steps
  // (Ctrl+wheel, Ctrl++, Ctrl+-); remembered with the splitter between sessions (QSettings).
  int tileSide() const;
  bool setTileSide(int side);
  bool zoomTiles(int steps);
  void restoreLayout();  // the splitter and tile size of the last session
  void saveLayout();

  // --- edits (all through the undo stack; false with lastError() when refused) ---------------
  bool mergeSelected();
  // Splits the selected cluster into k by Ward on its members' embeddings, after a preview
  // (interactive) or at once (preview = false).
  bool splitSelected(int k, bool preview = true);
  bool moveSelectedSequencesToNewCluster();
  bool moveSequences(const QVector<qint64>& sequences, qint64 cluster);
  // Assigns the selected clusters to the class with this index in the class list (0-based);
  // -1 clears their class.
  bool assignSelected(int classIndex);
  bool toggleReviewedSelected();
  bool toggleJunkSelected();
  bool renameSelected(const QString& name);
  bool markSelectedNotSame();
  bool createClass(const QString& name, const QString& color = QString());
  bool renameClass(qint64 classId, const QString& name);
  bool recolorClass(qint64 classId, const QString& color);
  bool deleteClass(qint64 classId);
  // Selects the next cluster (in view order) that is not reviewed; false when none is left.
  bool selectNextUnreviewed();

  // --- merge-candidate queue ---------------------------------------------------------------
  // Shows the nearest remaining pair; accept merges it, reject remembers "not this one".
  bool nextCandidate();
  bool acceptCandidate();
  bool rejectCandidate();
  QPair<qint64, qint64> currentCandidate() const { return m_candidate; }

  // --- state for the window and tests --------------------------------------------------------
  QUndoStack* undoStack() const;
  ClusterListModel* clusterModel() const { return m_clusters; }
  SequenceListModel* sequenceModel() const { return m_sequences; }
  QSortFilterProxyModel* clusterProxy() const;
  QListView* clusterView() const { return m_clusterView; }
  MessageBanner* messageBanner() const { return m_messageBanner; }
  QListView* sequenceView() const { return m_sequenceView; }
  ThumbnailLoader* thumbnails() const { return m_thumbs; }
  Curation* curation() const { return m_curation.get(); }
  Project* project() const;
  QString lastError() const { return m_lastError; }
  SessionProgress progress() const;
  // Every action with its shortcut, for menus and the help overlay.
  QList<QAction*> actionList() const { return m_actions; }
  QAction* action(const QString& id) const { return m_actionById.value(id); }
  std::vector<std::int64_t> selectedClusters() const;
  QVector<qint64> selectedSequences() const;
  void selectClusters(const QVector<qint64>& ids);
  void showHelp();
  // Sort order of the overview (index into the sort box: size, id, class, reviewed, cohesion,
  // similarity to the selected cluster).
  void setSortMode(int mode);
  // Opens the source frame of the current sequence with its box drawn.
  bool showFrameOfSelection();
  QImage lastFrameShown() const { return m_lastFrameShown; }
  // The page of class suggestions for unlabelled clusters, least confident first; confirming
  // assigns them all (one undo step per class, grouped in one macro).
  void showSuggestions();
  // Non-interactive form: the current page (up to `pageSize`) as (cluster, suggested class).
  // With `noFit`, also the clusters of the page that no existing class fits well (ClassSuggestion::fits).
  // A page of class suggestions (cluster, class), least confident first. `noFit` gets the clusters no
  // existing class fits, `why` a sentence per such cluster with the figures.
  QVector<QPair<qint64, qint64>> suggestionPage(int pageSize = 24, QSet<qint64>* noFit = nullptr,
                                                QHash<qint64, QString>* why = nullptr);
  bool confirmSuggestions(const QVector<QPair<qint64, qint64>>& page);
  // "Use as exemplar" (E) / "Use as negative" (Shift+E): asks for the selected sequences (their
  // middle patch, or every patch with allPatches) as exemplars of the current search, through
  // exemplarsRequested (the search panel stores them). False when no sequence is selected.
  bool useSelectionAsExemplar(bool negative, bool allPatches = false);

  // Used by EditCommand.
  bool replaying() const { return m_replaying; }
  // After an edit (`how` Edit), its undo or its redo (Undo / Redo, named `text`): the models follow
  // the result; a split or move selects the clusters it made and says which; an edit that took the
  // selection out of the filtered view selects the next cluster still in it; undo and redo select
  // and show the clusters they changed.
  enum class Applied { Edit, Undo, Redo };
  void applyResult(const EditResult& result, Applied how = Applied::Edit, const QString& text = QString());
  void reportError(const QString& what, const QString& message);
  // Rebuilds the undo stack and the models from the project's journal (after a failure, or at open).
  void resync();
  // Shows the project's current clustering afresh (a new Curation on it), e.g. after a job made a
  // new one; false (and says why in place of the views) when the project has none.
  bool loadClustering();
  // Two windows (or a window and the CLI) on one project: true when another connection committed
  // since this window last loaded (PRAGMA data_version). Then the view is reloaded from the project
  // (or reopened on the new current clustering), `what` is refused with a message saying so, and
  // the caller must not apply the edit: it was chosen on a view that no longer shows the project.
  bool refuseIfChangedElsewhere(const QString& what);
  // The same test without side effects (for undo/redo, which must not reload inside the stack).
  bool changedElsewhere();
  // Who made such a change, for the messages: "another window or program", or the running job.
  QString changedBy() const;
  // Reloads the view from the project: the journal and models, or the whole clustering when another
  // one became current.
  void reloadFromProject();

 Q_SIGNALS:
  void progressChanged(const QString& summary);
  void errorOccurred(const QString& message);
  void statusMessage(const QString& message);
  void exemplarsRequested(const QVector<qint64>& sequences, bool negative, bool allPatches);
  // One patch of a sequence as exemplar (the sequence view's context menu, "Use one patch").
  void patchExemplarRequested(qint64 patchId, bool negative);

 protected:
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void buildActions();
  bool refuse(const QString& why);  // says why an action cannot run (status, lastError); false
  ClusterDelegate* m_clusterDelegate = nullptr;
  QSplitter* m_splitter = nullptr;
  bool confirmSplit(const std::vector<std::vector<std::int64_t>>& groups);  // the split preview (workbench_dialogs.cpp)
  void rebuildClassList();
  void onClusterSelectionChanged();
  void updateProgress();
  // Runs an edit through the undo stack; false (with lastError) when it failed or was refused.
  bool push(const QString& text, std::function<EditResult(Curation&)> edit);
  int m_anchorRow = -1;  // the first selected proxy row when an edit started (-1: none)
  QString m_pendingText;  // that edit's name
  // The session saw another connection's commit: reload (after the undo stack's replay, if in one).
  void onChangedExternally();
  void unload();  // the session closes: drop the clustering and its views

  ProjectSession* m_session;
  std::unique_ptr<Curation> m_curation;
  std::unique_ptr<Assistant> m_assistant;  // null until first needed, or when the clustering has no embeddings
  bool m_assistantTried = false;
  QString m_assistantError;
  Assistant* assistant();  // loads it on first use (workbench.cpp)
  ThumbnailLoader* m_thumbs;
  ClusterListModel* m_clusters;
  ClusterProxyModel* m_proxy;
  SequenceListModel* m_sequences;
  SequenceDelegate* m_sequenceDelegate;
  QStackedWidget* m_stack;
  QLabel* m_placeholder;
  QListView* m_clusterView;
  QListView* m_sequenceView;
  QListWidget* m_classList;
  QLineEdit* m_search;
  QComboBox* m_sort;
  QComboBox* m_filter;
  QLabel* m_progressLabel;
  QLabel* m_candidateLabel;
  MessageBanner* m_messageBanner = nullptr;  // the last status message, above the grid
  QTimer* m_playTimer;
  int m_playStep = 0;
  QList<QAction*> m_actions;
  QHash<QString, QAction*> m_actionById;
  QString m_lastError;
  bool m_replaying = false;
  bool m_resyncQueued = false;
  QPair<qint64, qint64> m_candidate{0, 0};
  QImage m_lastFrameShown;
  QElapsedTimer m_newClusteringSaid;  // since "another program made a new clustering current" was said
};

}  // namespace reef::ui
