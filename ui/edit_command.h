#pragma once
// One undoable edit of the curation, Tiled-style: the command calls a project service (Curation),
// which writes the change and its journal entry in one transaction; undo and redo replay the
// journal. Because the journal lives in the project, a stack rebuilt from it after a restart can
// still undo. No exception leaves redo() or undo(): failures are reported through the workbench.

#include <QUndoCommand>

#include <functional>

#include "core/project/curation.h"

namespace reef::ui {

class Workbench;

class EditCommand : public QUndoCommand {
 public:
  using Edit = std::function<EditResult(Curation&)>;
  // A new edit: the first redo() runs `edit`.
  EditCommand(Workbench* workbench, const QString& text, Edit edit);
  // An entry restored from the journal: it is already applied (or undone) in the project.
  EditCommand(Workbench* workbench, const QString& text);

  void redo() override;
  void undo() override;
  // The edit failed or changed nothing on its first run (QUndoStack then drops the command).
  bool failed() const { return m_failed; }

 private:
  Workbench* m_workbench;
  Edit m_edit;
  bool m_first;
  bool m_failed = false;
};

}  // namespace reef::ui
