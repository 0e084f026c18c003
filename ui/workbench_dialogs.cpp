// The workbench's dialogs (ui/workbench.h): the split preview, the page of class suggestions, the
// key help.
#include "ui/workbench.h"

#include <QAbstractSpinBox>
#include <QAction>
#include <QApplication>
#include <QComboBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QEvent>
#include <QHBoxLayout>
#include <QHelpEvent>
#include <QInputDialog>
#include <QItemSelectionModel>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QListView>
#include <QListWidget>
#include <QMenu>
#include <QMessageBox>
#include <QColorDialog>
#include <QMouseEvent>
#include <QPainter>
#include <QPushButton>
#include <QPen>
#include <QSet>
#include <QSignalBlocker>
#include <QSortFilterProxyModel>
#include <QSplitter>
#include <QStackedWidget>
#include <QTextBrowser>
#include <QTimer>
#include <QUndoStack>
#include <QVBoxLayout>

#include <chrono>

#include "core/project/assist.h"
#include "core/project/cluster_service.h"
#include "core/project/curation.h"
#include "core/project/frames.h"
#include "core/project/project.h"
#include "core/project/queries.h"
#include "ui/cluster_models.h"
#include "ui/cluster_proxy_model.h"
#include "ui/delegates.h"
#include "ui/edit_command.h"
#include "ui/thumbnail_loader.h"

namespace reef::ui {

// The split preview: each proposed group with up to 12 of its sequences; true when the person
// chooses Split. A tile whose thumbnail is not decoded yet is drawn as a placeholder and redrawn as
// soon as the loader delivers it (the dialog asks for every tile it shows).
bool Workbench::confirmSplit(const std::vector<std::vector<std::int64_t>>& groups) {
  QDialog dlg(this);
  dlg.setWindowTitle(tr("Split preview"));
  auto* layout = new QVBoxLayout(&dlg);
  layout->addWidget(new QLabel(tr("Ward on the members' embeddings proposes %1 groups:").arg(groups.size()), &dlg));
  auto* row = new QHBoxLayout;
  std::vector<QLabel*> strips;
  std::vector<std::vector<qint64>> patches(groups.size());
  for (size_t g = 0; g < groups.size(); ++g) {
    auto* col = new QVBoxLayout;
    col->addWidget(new QLabel(tr("<b>Group %1</b>: %2 sequences").arg(g + 1).arg(groups[g].size()), &dlg));
    auto* strip = new QLabel(&dlg);
    strip->setObjectName(QStringLiteral("splitGroup%1").arg(g + 1));
    for (size_t i = 0; i < std::min<size_t>(groups[g].size(), 12); ++i)
      patches[g].push_back(firstPatchOfSequence(*project(), groups[g][i]));
    strips.push_back(strip);
    col->addWidget(strip);
    col->addStretch();
    row->addLayout(col);
  }
  // Draws every strip from the cache; asks for (and leaves a placeholder at) each tile not decoded.
  auto draw = [&] {
    for (size_t g = 0; g < strips.size(); ++g) {
      QPixmap pm(4 * 66, 66 * ((static_cast<int>(patches[g].size()) + 3) / 4));
      pm.fill(Qt::white);
      QPainter p(&pm);
      for (size_t i = 0; i < patches[g].size(); ++i) {
        const QImage img = m_thumbs->patch(patches[g][i]);
        const QRect r(static_cast<int>(i % 4) * 66, static_cast<int>(i / 4) * 66, 64, 64);
        if (img.isNull()) p.fillRect(r, QColor(40, 60, 75));
        else p.drawImage(r, img);
      }
      p.end();
      strips[g]->setPixmap(pm);
    }
  };
  draw();
  QSet<qint64> shown;
  for (const auto& g : patches)
    for (qint64 id : g) shown.insert(id);
  connect(m_thumbs, &ThumbnailLoader::loaded, &dlg, [&](qint64 id) {
    if (shown.contains(id)) draw();
  });
  layout->addLayout(row);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, &dlg);
  buttons->button(QDialogButtonBox::Ok)->setText(tr("Split"));
  connect(buttons, &QDialogButtonBox::accepted, &dlg, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, &dlg, &QDialog::reject);
  layout->addWidget(buttons);
  return dlg.exec() == QDialog::Accepted;
}

namespace {

QString className(const std::vector<reef::ClassRow>& classes, qint64 id) {
  for (const auto& c : classes)
    if (c.id == id) return QString::fromStdString(c.name);
  return QString();
}

// "#12 → sand" for a tile that will get a class, "#12 → none (sand ?)" for one left without.
void setSuggestionTileText(QListWidgetItem* item, const std::vector<reef::ClassRow>& classes) {
  const qint64 cluster = item->data(Qt::UserRole).toLongLong();
  const qint64 chosen = item->data(Qt::UserRole + 1).toLongLong();
  const bool fits = item->data(Qt::UserRole + 3).toBool();
  const QString suggested = className(classes, item->data(Qt::UserRole + 2).toLongLong());
  if (chosen) item->setText(QObject::tr("#%1 → %2%3").arg(cluster).arg(className(classes, chosen), fits ? QString() : QStringLiteral(" ?")));
  else item->setText(QObject::tr("#%1 → none (%2 ?)").arg(cluster).arg(suggested));
}

}  // namespace

void Workbench::showSuggestions() {
  m_lastError.clear();
  QSet<qint64> noFit;
  QHash<qint64, QString> why;
  auto page = suggestionPage(24, &noFit, &why);
  if (page.isEmpty()) return;
  QDialog dlg(this);
  dlg.setObjectName(QStringLiteral("suggestionsDialog"));
  dlg.setWindowTitle(tr("Suggested classes (least confident first)"));
  auto* layout = new QVBoxLayout(&dlg);
  auto* status = new QLabel(&dlg);
  status->setObjectName(QStringLiteral("suggestionsStatus"));
  status->setWordWrap(true);
  layout->addWidget(status);
  auto* list = new QListWidget(&dlg);
  list->setViewMode(QListView::IconMode);
  list->setIconSize(QSize(96, 96));
  list->setGridSize(QSize(150, 140));
  list->setResizeMode(QListView::Adjust);
  auto classes = m_curation->classes();
  // Each tile shows up to four patches of its cluster; patches not decoded yet are loaded now (not
  // only those the main grid has scrolled past), and the page cannot be confirmed until every tile
  // is drawn: a blank tile must never be confirmed blind.
  struct Tile {
    QListWidgetItem* item;
    QVector<qint64> reps;
  };
  std::vector<Tile> tiles;
  for (const auto& p : page) {
    Tile t;
    int row = m_clusters->rowOf(p.first);
    if (row >= 0)
      for (const QVariant& v : m_clusters->index(row).data(PatchIdsRole).toList())
        if (t.reps.size() < 4) t.reps << v.toLongLong();
    t.item = new QListWidgetItem(list);
    t.item->setData(Qt::UserRole, QVariant::fromValue<qint64>(p.first));
    t.item->setData(Qt::UserRole + 2, QVariant::fromValue<qint64>(p.second));  // the suggestion
    const bool fits = !noFit.contains(p.first);
    t.item->setData(Qt::UserRole + 3, fits);
    // A tile no existing class fits starts as "left without a class": Enter does not label it; a
    // click takes the suggestion (then the next class, and back to none).
    t.item->setData(Qt::UserRole + 1, QVariant::fromValue<qint64>(fits ? p.second : 0));
    if (!fits) {
      t.item->setForeground(QColor(190, 40, 40));
      t.item->setToolTip(tr("No existing class fits well; the nearest is '%1'. %2 It stays without a class unless you click it; "
                            "or give it a new class (C) after closing this page.")
                             .arg(className(classes, p.second), why.value(p.first)));
    }
    setSuggestionTileText(t.item, classes);
    tiles.push_back(t);
  }
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, &dlg);
  QPushButton* confirm = buttons->button(QDialogButtonBox::Ok);
  confirm->setText(tr("Confirm page"));
  QSet<qint64> failed;  // patches the loader could not decode: drawn as a cross, not waited for
  const int noFitCount = noFit.size();
  auto refresh = [this, &tiles, &failed, confirm, status, noFitCount] {
    int waiting = 0;
    for (const Tile& t : tiles) {
      QPixmap pm(96, 96);
      pm.fill(QColor(40, 60, 75));
      QPainter painter(&pm);
      bool complete = true;
      for (int i = 0; i < t.reps.size(); ++i) {
        const QRect cell((i % 2) * 48, (i / 2) * 48, 48, 48);
        if (failed.contains(t.reps[i])) {
          painter.setPen(QPen(QColor(200, 60, 60), 2));
          painter.drawLine(cell.topLeft(), cell.bottomRight());
          painter.drawLine(cell.topRight(), cell.bottomLeft());
          continue;
        }
        const QImage img = m_thumbs->patch(t.reps[i]);
        if (img.isNull()) complete = false;
        else painter.drawImage(cell, img);
      }
      painter.end();
      t.item->setIcon(QIcon(pm));
      waiting += !complete;
    }
    confirm->setEnabled(waiting == 0);
    status->setText(waiting ? tr("Loading the thumbnails of %1 of %2 tiles; the page can be confirmed once every tile is "
                                 "drawn.")
                                  .arg(waiting)
                                  .arg(tiles.size())
                            : tr("Check each tile's class. Clicking a tile changes it to the next class (after the last: "
                                 "none); confirm the page with Enter (Esc: nothing changes).") +
                                  (noFitCount ? tr(" %1 tile(s) marked ? fit no existing class well: they stay without a "
                                                   "class unless you click them.")
                                                    .arg(noFitCount)
                                              : QString()));
  };
  connect(m_thumbs, &ThumbnailLoader::loaded, &dlg, [this, &failed, &refresh](qint64 id) {
    if (!m_thumbs->isCached(id)) failed.insert(id);
    refresh();
  });
  refresh();
  // Clicking a tile steps its class: the suggestion, the other classes in order, then none (left
  // without a class), and round again; a correction is one click per step.
  connect(list, &QListWidget::itemClicked, &dlg, [classes](QListWidgetItem* item) {
    const qint64 suggested = item->data(Qt::UserRole + 2).toLongLong();
    QVector<qint64> cycle{suggested};
    for (const auto& c : classes)
      if (c.id != suggested) cycle << c.id;
    cycle << 0;
    const int at = cycle.indexOf(item->data(Qt::UserRole + 1).toLongLong());
    item->setData(Qt::UserRole + 1, QVariant::fromValue<qint64>(cycle[(at + 1) % cycle.size()]));
    setSuggestionTileText(item, classes);
  });
  layout->addWidget(list, 1);
  connect(buttons, &QDialogButtonBox::accepted, &dlg, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, &dlg, &QDialog::reject);
  layout->addWidget(buttons);
  dlg.resize(720, 520);
  if (dlg.exec() != QDialog::Accepted) return;
  QVector<QPair<qint64, qint64>> confirmed;
  for (int i = 0; i < list->count(); ++i)
    if (const qint64 cls = list->item(i)->data(Qt::UserRole + 1).toLongLong())
      confirmed << qMakePair(list->item(i)->data(Qt::UserRole).toLongLong(), cls);
  if (confirmed.isEmpty()) {
    Q_EMIT statusMessage(tr("Nothing confirmed: every tile of the page was left without a class."));
    return;
  }
  if (confirmSuggestions(confirmed)) {
    const int left = list->count() - confirmed.size();
    Q_EMIT statusMessage(left ? tr("Confirmed %1 suggested class(es); %2 tile(s) left without a class (Ctrl+Z undoes the page).")
                                    .arg(confirmed.size())
                                    .arg(left)
                              : tr("Confirmed %1 suggested class(es) (Ctrl+Z undoes the page).").arg(confirmed.size()));
  }
}

void Workbench::showHelp() {
  QString html = tr("<h3>Keyboard</h3><table cellspacing=4>");
  for (QAction* a : m_actions) {
    if (a->shortcut().isEmpty()) continue;
    html += QStringLiteral("<tr><td><b>%1</b></td><td>%2</td></tr>")
                .arg(a->shortcut().toString(QKeySequence::NativeText).toHtmlEscaped(), a->text().remove(QLatin1Char('&')).toHtmlEscaped());
  }
  html += tr("</table><p>Click, Shift+click and Ctrl+click select ranges and several tiles; arrow keys move; "
             "drag sequences onto a tile to move them.</p>");
  auto* box = new QMessageBox(QMessageBox::NoIcon, tr("Merge workbench keys"), html, QMessageBox::Close, this);
  box->setObjectName(QStringLiteral("helpOverlay"));
  box->setAttribute(Qt::WA_DeleteOnClose);
  box->open();
}

}  // namespace reef::ui
