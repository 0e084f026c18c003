#include "ui/edit_command.h"

#include "ui/workbench.h"

namespace reef::ui {

namespace {
QString changedElsewhereText(const Workbench* w) {
  return QStringLiteral("the project was changed by %1; nothing was changed, the view is reloaded to show the "
                        "project as it is now")
      .arg(w->changedBy());
}
}  // namespace

EditCommand::EditCommand(Workbench* workbench, const QString& text, Edit edit)
    : m_workbench(workbench), m_edit(std::move(edit)), m_first(true) {
  setText(text);
}

EditCommand::EditCommand(Workbench* workbench, const QString& text) : m_workbench(workbench), m_first(false) {
  setText(text);
}

void EditCommand::redo() {
  if (m_workbench->replaying()) return;
  Curation* c = m_workbench->curation();
  try {
    if (m_first) {
      m_first = false;
      EditResult r = m_edit(*c);
      if (r.journalId == 0) {  // nothing changed: not an undo step
        m_failed = true;
        setObsolete(true);
        return;
      }
      m_workbench->applyResult(r);
    } else {
      if (m_workbench->changedElsewhere()) {
        m_workbench->reportError(QStringLiteral("Redo %1").arg(text()), changedElsewhereText(m_workbench));
        return;
      }
      m_workbench->applyResult(c->redo(), Workbench::Applied::Redo, text());
    }
  } catch (const std::exception& e) {
    m_failed = true;
    setObsolete(true);
    m_workbench->reportError(text(), QString::fromUtf8(e.what()));
  }
}

void EditCommand::undo() {
  if (m_workbench->replaying()) return;
  if (m_workbench->changedElsewhere()) {
    // Undoing now could undo someone else's edit: reload (deferred) and let the person look first.
    m_workbench->reportError(QStringLiteral("Undo %1").arg(text()), changedElsewhereText(m_workbench));
    return;
  }
  try {
    m_workbench->applyResult(m_workbench->curation()->undo(), Workbench::Applied::Undo, text());
  } catch (const std::exception& e) {
    m_workbench->reportError(QStringLiteral("Undo %1").arg(text()), QString::fromUtf8(e.what()));
  }
}

}  // namespace reef::ui
