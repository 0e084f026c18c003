#pragma once
// The compute settings the GUI shares (Tools > Precision): which arithmetic resnet18 runs in for
// embedding, the heatmap preview and training, as reefsearch's --precision (auto, fp32, bf16;
// core/embed/descriptor.h). Kept in QSettings "compute/precision"; auto unless changed. Safe to
// read from any thread (QSettings is reentrant).

#include <QActionGroup>
#include <QMenu>
#include <QSettings>
#include <QString>

#include <string>

#include "core/embed/descriptor.h"

namespace reef::ui {

inline std::string precisionSetting() {
  const QString v = QSettings().value(QStringLiteral("compute/precision"), QStringLiteral("auto")).toString();
  return v == QLatin1String("fp32") || v == QLatin1String("bf16") ? v.toStdString() : std::string("auto");
}

inline void setPrecisionSetting(const std::string& v) {
  QSettings().setValue(QStringLiteral("compute/precision"), QString::fromStdString(v));
}

// Fills `menu` with the three exclusive choices, the current one checked.
inline void addPrecisionChoices(QMenu* menu) {
  const std::string here = cpuHasBf16() ? "bf16" : "fp32";
  const struct {
    const char* value;
    QString text;
  } choices[] = {
      {"auto", QMenu::tr("&Auto (bf16 where the CPU has it; here %1)").arg(QString::fromStdString(here))},
      {"fp32", QMenu::tr("&fp32 (exact)")},
      {"bf16", QMenu::tr("&bf16 (about 1.5x faster where the CPU has bf16; emulated, slower, elsewhere)")},
  };
  auto* group = new QActionGroup(menu);
  group->setExclusive(true);
  const std::string current = precisionSetting();
  for (const auto& c : choices) {
    QAction* a = menu->addAction(c.text);
    a->setCheckable(true);
    a->setChecked(current == c.value);
    a->setObjectName(QStringLiteral("precision_") + QLatin1String(c.value));
    a->setStatusTip(QMenu::tr("ResNet18 arithmetic for embedding, the heatmap preview and training; the classic "
                              "backend always computes in fp32"));
    group->addAction(a);
    const std::string value = c.value;
    QObject::connect(a, &QAction::triggered, menu, [value] { setPrecisionSetting(value); });
  }
}

}  // namespace reef::ui
