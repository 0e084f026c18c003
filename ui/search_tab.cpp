#include "ui/search_tab.h"

#include <QAction>
#include <QSettings>
#include <QSplitter>
#include <QUndoStack>
#include <QVBoxLayout>

#include "ui/message_banner.h"
#include "ui/project_session.h"
#include "ui/widget_actions.h"

namespace reef::ui {

SearchTab::SearchTab(ProjectSession* session, QWidget* parent) : QWidget(parent), m_session(session) {
  setObjectName(QStringLiteral("searchTab"));
  m_panel = new SearchPanel(session, this);
  m_preview = new PreviewPanel(this);
  auto* split = new QSplitter(Qt::Horizontal, this);
  split->addWidget(m_panel);
  split->addWidget(m_preview);
  split->setStretchFactor(0, 0);
  split->setStretchFactor(1, 1);
  split->setSizes({460, 800});
  split->setCollapsible(0, false);
  split->setObjectName(QStringLiteral("searchSplitter"));
  m_splitter = split;
  m_banner = new MessageBanner(this);
  m_banner->setObjectName(QStringLiteral("searchMessage"));
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(m_banner);
  layout->addWidget(split);
  connect(this, &SearchTab::statusMessage, m_banner, &MessageBanner::showMessage);
  // Ctrl+Z / Ctrl+Shift+Z (Ctrl+Y) in this tab undo and redo exemplar edits (the workbench's keys
  // act in the workbench tab; Edit > Undo follows the tab shown, ui/main_window.cpp).
  QAction* undo = m_panel->undoStack()->createUndoAction(this, tr("&Undo"));
  undo->setShortcut(QKeySequence::Undo);
  undo->setObjectName(QStringLiteral("searchUndo"));
  QAction* redo = m_panel->undoStack()->createRedoAction(this, tr("&Redo"));
  redo->setShortcuts({QKeySequence(tr("Ctrl+Shift+Z")), QKeySequence(tr("Ctrl+Y"))});
  redo->setObjectName(QStringLiteral("searchRedo"));
  for (QAction* a : {undo, redo}) {
    a->setShortcutContext(Qt::WidgetWithChildrenShortcut);
    addAction(a);
  }
  connect(m_panel, &SearchPanel::exemplarsChanged, this, [this] {
    m_preview->setKnownBoxes(m_panel->knownBoxes());
    m_preview->exemplarsChanged();
  });
  connect(m_panel, &SearchPanel::searchChanged, this, [this](const QString& s, double hold) {
    m_preview->setKnownBoxes(m_panel->knownBoxes());
    m_preview->setSearch(s, hold);
  });
  connect(m_preview, &PreviewPanel::boxExemplarRequested, this,
          [this](const PreviewSource& s, qint64 frame, const QRect& box, bool negative) { m_panel->addBox(s, frame, box, negative); });
  connect(m_panel, &SearchPanel::statusMessage, this, &SearchTab::statusMessage);
  connect(m_preview, &PreviewPanel::statusMessage, this, &SearchTab::statusMessage);
  connect(session, &ProjectSession::opened, this, &SearchTab::attach);
  connect(session, &ProjectSession::aboutToClose, this, &SearchTab::detach);
  // Exemplars added by the CLI or another window show up, in the list and in the preview's heatmap
  // (a stale undo step is refused there).
  connect(session, &ProjectSession::changedExternally, this, [this] {
    const QString before = m_panel->stateSignature(), modelBefore = m_panel->resolvedModel();
    m_panel->reload();
    if (m_panel->stateSignature() == before) {  // nothing of this search changed: its history stands
      // A re-clustering (here or elsewhere) gave the clustering another model: the preview follows.
      if (m_panel->resolvedModel() != modelBefore) m_preview->exemplarsChanged();
      return;
    }
    // The history was made on the search as it was; an undo would drop the other program's change.
    if (m_session->exemplarUndo()->count() > 0) {
      m_session->exemplarUndo()->clear();
      Q_EMIT statusMessage(tr("Another window or program changed search '%1'; it is shown now, and its exemplar "
                              "undo history was cleared.")
                               .arg(m_panel->search()));
    }
    m_preview->setKnownBoxes(m_panel->knownBoxes());
    m_preview->setSearch(m_panel->search(), m_panel->settings().holdSeconds);
    m_preview->exemplarsChanged();
  });
  if (session->isOpen()) attach();
}

SearchTab::~SearchTab() {
  m_session->exemplarUndo()->clear();  // its commands point at this tab's panel
  detach();
}

void SearchTab::restoreLayout() {
  const QByteArray state = QSettings().value(QStringLiteral("search/splitter")).toByteArray();
  if (!state.isEmpty()) m_splitter->restoreState(state);
}

void SearchTab::saveLayout() { QSettings().setValue(QStringLiteral("search/splitter"), m_splitter->saveState()); }

void SearchTab::attach() {
  m_panel->setProject(project());
  m_preview->setProject(project(), m_session->path());
  m_preview->setKnownBoxes(m_panel->knownBoxes());
  m_preview->setSearch(m_panel->search(), m_panel->settings().holdSeconds);
}

void SearchTab::detach() {
  m_preview->setProject(nullptr, QString());
  m_panel->setProject(nullptr);
}

Project* SearchTab::project() const { return m_session->project(); }

}  // namespace reef::ui
