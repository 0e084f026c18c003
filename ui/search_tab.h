#pragma once
// The search tab (ui/search_tab.cpp): the exemplar panel (ui/search_panel.h) and the live preview
// (ui/preview_view.h) side by side.

#include <QWidget>

#include "ui/search_panel.h"

class QSplitter;

namespace reef {
class Project;
}

namespace reef::ui {

class MessageBanner;
class PreviewPanel;
class ProjectSession;

// The "Search" tab: the search panel and the live preview side by side, on the window's project
// session (so that its exemplar edits are not "changes by another program" to the workbench).
// Wires the preview's boxes into the panel and the panel's changes into the preview.
class SearchTab : public QWidget {
  Q_OBJECT
 public:
  // Follows `session` (which must outlive the tab): shows its project while one is open.
  explicit SearchTab(ProjectSession* session, QWidget* parent = nullptr);
  ~SearchTab() override;
  SearchPanel* panel() const { return m_panel; }
  PreviewPanel* preview() const { return m_preview; }
  MessageBanner* messageBanner() const { return m_banner; }
  // The splitter between the exemplar panel and the preview, remembered between sessions (QSettings).
  void restoreLayout();
  void saveLayout();
  QSplitter* splitter() const { return m_splitter; }
  Project* project() const;

 Q_SIGNALS:
  void statusMessage(const QString& message);

 private:
  void attach();  // the session opened a project
  void detach();  // it is about to close it
  ProjectSession* m_session;
  SearchPanel* m_panel;
  PreviewPanel* m_preview;
  MessageBanner* m_banner = nullptr;  // the last status message, above the panels
  QSplitter* m_splitter = nullptr;
};

}  // namespace reef::ui
