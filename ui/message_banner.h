#pragma once
// A one-line (wrapping) banner for what the person's last action did or why it was refused, shown
// where they look (above the workbench grid, above the search preview) rather than in the main
// window's status bar under the jobs panel. It stays until the next message or `timeoutMs`.

#include <QLabel>
#include <QTimer>

namespace reef::ui {

class MessageBanner : public QLabel {
  Q_OBJECT
 public:
  explicit MessageBanner(QWidget* parent = nullptr, int timeoutMs = 10000) : QLabel(parent) {
    setWordWrap(true);
    setStyleSheet(
        QStringLiteral("QLabel { background: #e3efff; border: 1px solid #7aa7e0; border-radius: 3px; padding: 4px 8px; }"));
    hide();
    m_timer.setSingleShot(true);
    m_timer.setInterval(timeoutMs);
    connect(&m_timer, &QTimer::timeout, this, &QWidget::hide);
  }

 public Q_SLOTS:
  void showMessage(const QString& text) {
    setText(text);
    setVisible(!text.isEmpty());
    if (!text.isEmpty()) m_timer.start();
  }

 private:
  QTimer m_timer;
};

}  // namespace reef::ui
