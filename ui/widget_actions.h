#pragma once
// A keyboard action of a panel: named (objectName, for tests and the help), with its shortcut active
// while the focus is anywhere inside `holder` (Qt::WidgetWithChildrenShortcut), owned by `owner`.

#include <QAction>
#include <QKeySequence>
#include <QString>
#include <QWidget>

#include <functional>

namespace reef::ui {

inline QAction* addPanelAction(QWidget* owner, QWidget* holder, const QString& id, const QString& text,
                               const QKeySequence& key, std::function<void()> f) {
  auto* a = new QAction(text, owner);
  a->setObjectName(id);
  a->setShortcut(key);
  a->setShortcutContext(Qt::WidgetWithChildrenShortcut);
  QObject::connect(a, &QAction::triggered, owner, std::move(f));
  holder->addAction(a);
  return a;
}

}  // namespace reef::ui
