#pragma once
// A one-line (wrapping) banner for what the person's last action did or why it was refused, shown
// where they look (above the workbench grid, above the search preview) rather than in the main
// window's status bar under the jobs panel. A new message is highlighted; after `fadeMs` it stays,
// dimmed, until the next one. The banner keeps its place, so the views below never jump.

#include <QLabel>
#include <QTimer>

namespace reef::ui {

class MessageBanner : public QLabel {
  Q_OBJECT
 public:
  explicit MessageBanner(QWidget* parent = nullptr, int fadeMs = 10000) : QLabel(parent) {
    setWordWrap(true);
    // As tall as its text, never taller: the views below take the rest of the height.
    setSizePolicy(QSizePolicy::Preferred, QSizePolicy::Maximum);
    setText(tr("What your edits do shows here."));
    setFresh(false);
    m_timer.setSingleShot(true);
    m_timer.setInterval(fadeMs);
    connect(&m_timer, &QTimer::timeout, this, [this] { setFresh(false); });
  }
  bool isFresh() const { return m_fresh; }  // highlighted: a message of the last fadeMs

 public Q_SLOTS:
  void showMessage(const QString& text) {
    if (text.isEmpty()) return;
    setText(text);
    setFresh(true);
    m_timer.start();
  }

 private:
  void setFresh(bool fresh) {
    m_fresh = fresh;
    setStyleSheet(fresh ? QStringLiteral("QLabel { background: #e3efff; border: 1px solid #7aa7e0; border-radius: 3px; "
                                         "padding: 4px 8px; }")
                        : QStringLiteral("QLabel { color: #666666; border: 1px solid transparent; padding: 4px 8px; }"));
  }
  QTimer m_timer;
  bool m_fresh = false;
};

}  // namespace reef::ui
