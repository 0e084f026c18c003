#pragma once
// The open project as a document (Tiled's sense): the one read-write connection the window's
// widgets share, the undo stacks of its edits, change detection (another window, the CLI or a job
// committed), WAL checkpoints on a worker, and the time spent with the project open. The workbench,
// the search tab and the main window attach to one session and follow its signals; none of them
// opens a connection of its own, and they read and write only through core/project services.

#include <QElapsedTimer>
#include <QObject>
#include <QString>

#include <cstdint>
#include <future>
#include <memory>

class QTimer;
class QUndoStack;

namespace reef {
class Project;
}

namespace reef::ui {

class ProjectSession : public QObject {
  Q_OBJECT
 public:
  explicit ProjectSession(QObject* parent = nullptr);
  ~ProjectSession() override;

  // Opens `path` read-write, then closes the project open before, if any. False, with lastError(),
  // when it cannot be opened (missing, not a project, from a newer version, ...): then the project
  // open before stays open.
  bool open(const QString& path);
  // Records the time spent, waits for a running checkpoint, clears the undo stacks and closes.
  void close();
  bool isOpen() const { return m_project != nullptr; }
  Project* project() const { return m_project.get(); }
  QString path() const { return m_path; }  // absolute; empty when closed
  QString lastError() const { return m_lastError; }

  // The document's undo stacks, cleared when the project closes: the curation edits (the
  // workbench rebuilds this one from the project's journal, so it survives restarts) and the
  // exemplar edits of the searches (this session only; 200 steps, each holds two copies of a search).
  QUndoStack* curationUndo() const { return m_curationUndo; }
  QUndoStack* exemplarUndo() const { return m_exemplarUndo; }

  // Change detection through PRAGMA data_version, which moves only when another connection commits.
  // changedElsewhere(): a commit by someone else since the session last looked. The session polls
  // every `pollMilliseconds` and emits changedExternally() once per change seen (then marks it
  // seen); it is the only one that marks changes seen, so every view hears of each change.
  bool changedElsewhere();
  void markSeen();
  void setPollInterval(int milliseconds);
  // Looks now rather than at the next poll: when another connection committed, marks it seen and
  // emits changedExternally() (every view reloads); false when nothing changed.
  bool checkNow();
  // Who a change seen now comes from, for the messages of the views: while a job of this window
  // runs (the main window says which), its own commits move data_version too, so it is named
  // rather than "another window or program".
  void setRunningJob(const QString& title) { m_runningJob = title; }
  QString changedBy() const;

  // Time spent with this project open in the studio, over every session (stored in the project).
  qint64 secondsSpent() const;

 Q_SIGNALS:
  void opened();
  void aboutToClose();  // the connection is still usable here
  void closed();
  void changedExternally();

 private:
  std::int64_t dataVersion();
  void poll();
  void startCheckpoint();
  void saveTimeSpent();

  std::unique_ptr<Project> m_project;
  QString m_path, m_lastError;
  QUndoStack* m_curationUndo;
  QUndoStack* m_exemplarUndo;
  QTimer* m_pollTimer;
  QTimer* m_checkpointTimer;
  std::int64_t m_seenVersion = -1;
  QString m_runningJob;
  // WAL checkpoints run on a worker with their own connection, never inside an edit's commit (a
  // checkpoint of a large WAL with synchronous=FULL can take a second).
  std::future<void> m_checkpoint;
  QElapsedTimer m_clock;
  qint64 m_secondsBefore = 0;
};

}  // namespace reef::ui
