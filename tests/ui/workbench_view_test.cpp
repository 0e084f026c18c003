// QtTest of the merge workbench's views: tiles zoom and the remembered layout, the merge queue's
// hint, a drag over a tile, the suggestions dialog (split from workbench_test.cpp).

#include <QAbstractItemModelTester>
#include <algorithm>
#include <set>
#include <QApplication>
#include <QTimer>
#include <QPushButton>
#include <QListWidget>
#include <QScrollBar>
#include <QLineEdit>
#include <QLabel>
#include <QDialogButtonBox>
#include <QDialog>
#include <QComboBox>
#include <QInputDialog>
#include <QItemSelectionModel>
#include <QAction>
#include <QListView>
#include <QSet>
#include <QSettings>
#include <QMimeData>
#include <QDragMoveEvent>
#include <memory>
#include <functional>
#include <QSplitter>
#include <QWheelEvent>
#include <QSignalSpy>
#include <QPainter>
#include <QStandardItemModel>
#include "ui/cluster_proxy_model.h"
#include <QSortFilterProxyModel>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QUndoStack>
#include <QComboBox>
#include <QtTest>

#include "core/project/cluster_service.h"
#include "ui/message_banner.h"
#include "core/project/curation.h"
#include "core/project/embed_service.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/synth/synth.h"
#include "core/util/job.h"
#include "tests/common/ui_fixture.h"
#include "tests/ui/workbench_fixture.h"
#include "ui/cluster_models.h"
#include "ui/main_window.h"
#include "ui/project_session.h"
#include "ui/delegates.h"
#include "ui/thumbnail_loader.h"
#include "ui/workbench.h"

using namespace reef;
using namespace reef::ui;

class WorkbenchViewTest : public test::WorkbenchFixture {
  Q_OBJECT

 private Q_SLOTS:
  void initTestCase() { setUp(); }

  // Zoom: Ctrl+wheel and Ctrl+-/+ change the tile size; the smallest is a dense overview (at least
  // 60 tiles in a 1600 x 1000 window); tile size, splitter and sort are remembered by the next window.
  void tilesZoomDenselyAndTheLayoutIsRemembered() {
    QByteArray splitterState;
    {
      ProjectSession wSession;
      Workbench w(&wSession);
      w.resize(1600, 940);  // a maximised 1600 x 1000 window less its title and menu bars
      show(w);
      QVERIFY(openIn(w, freshProject()));
      QCOMPARE(w.tileSide(), 128);
      auto visibleTiles = [&] {
        int n = 0;
        const QRect port = w.clusterView()->viewport()->rect();
        for (int r = 0; r < w.clusterProxy()->rowCount(); ++r)
          n += port.contains(w.clusterView()->visualRect(w.clusterProxy()->index(r, 0)));
        return n;
      };
      const int at128 = visibleTiles();
      QWheelEvent down(QPointF(50, 50), w.clusterView()->viewport()->mapToGlobal(QPoint(50, 50)), QPoint(), QPoint(0, -120),
                       Qt::NoButton, Qt::ControlModifier, Qt::NoScrollPhase, false);
      QApplication::sendEvent(w.clusterView()->viewport(), &down);
      QCOMPARE(w.tileSide(), 96);
      w.clusterView()->setFocus();
      QTest::keyClick(w.clusterView(), Qt::Key_Minus, Qt::ControlModifier);
      QTest::keyClick(w.clusterView(), Qt::Key_Minus, Qt::ControlModifier);
      QTest::keyClick(w.clusterView(), Qt::Key_Minus, Qt::ControlModifier);  // already the smallest
      QCOMPARE(w.tileSide(), 40);
      QTest::keyClick(w.clusterView(), Qt::Key_Plus, Qt::ControlModifier);  // Ctrl++ zooms back in
      QCOMPARE(w.tileSide(), 64);
      QTest::keyClick(w.clusterView(), Qt::Key_Minus, Qt::ControlModifier);
      QCOMPARE(w.tileSide(), 40);
      // The template has 8 clusters: capacity, not count, is what the layout gives.
      const QSize grid = w.clusterView()->gridSize();
      const QSize port = w.clusterView()->viewport()->size();
      const int capacity = (port.width() / grid.width()) * (port.height() / grid.height());
      QVERIFY2(capacity >= 60, qPrintable(QStringLiteral("%1 tiles fit (grid %2x%3 in %4x%5)")
                                              .arg(capacity).arg(grid.width()).arg(grid.height()).arg(port.width()).arg(port.height())));
      QVERIFY(visibleTiles() >= at128);
      auto* split = w.findChild<QSplitter*>(QStringLiteral("workbenchSplitter"));
      QVERIFY(split);
      split->setSizes({900, 500, 200});
      splitterState = split->saveState();
      w.saveLayout();
      // The sort drop-down: "By id" is remembered; "Most similar to the selected" (it needs a
      // selection) is not, so the next window keeps "By id".
      auto* sortBox = w.findChild<QComboBox*>(QStringLiteral("clusterSort"));
      sortBox->setCurrentIndex(ClusterProxyModel::ById);
      sortBox->setCurrentIndex(ClusterProxyModel::MostSimilar);
    }
    {
      // Nothing remembered (a first run): the overview, where the merging happens, is the widest pane.
      QSettings().remove(QStringLiteral("workbench/splitter"));
      ProjectSession firstSession;
      Workbench first(&firstSession);
      first.resize(1440, 800);
      show(first);
      QVERIFY(openIn(first, freshProject()));
      first.restoreLayout();
      QApplication::processEvents();
      const QList<int> sizes = first.findChild<QSplitter*>(QStringLiteral("workbenchSplitter"))->sizes();
      QVERIFY2(sizes.size() == 3 && sizes[0] > sizes[1] && sizes[0] > sizes[2],
               qPrintable(QStringLiteral("%1 %2 %3").arg(sizes.value(0)).arg(sizes.value(1)).arg(sizes.value(2))));
      QSettings().setValue(QStringLiteral("workbench/splitter"), splitterState);
    }
    ProjectSession againSession;
    Workbench again(&againSession);
    again.restoreLayout();
    QCOMPARE(again.tileSide(), 40);
    QCOMPARE(again.findChild<QComboBox*>(QStringLiteral("clusterSort"))->currentIndex(), int(ClusterProxyModel::ById));
    QCOMPARE(again.findChild<QSplitter*>(QStringLiteral("workbenchSplitter"))->saveState(), splitterState);
    QVERIFY(again.setTileSide(128));
  }

  // The merge queue's hint does not go stale: after an undo it says the clusters changed and offers
  // no pair until Q asks again.
  void mergeQueueHintFollowsUndo() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    embedAndCluster(path, 8);
    QVERIFY(openIn(w, path));
    auto* hint = w.findChild<QLabel*>(QStringLiteral("mergeQueueHint"));
    QVERIFY(hint);
    QVERIFY2(w.nextCandidate(), qPrintable(w.lastError()));
    QVERIFY(hint->text().contains("look alike"));
    QVERIFY(w.acceptCandidate());
    const auto next = w.currentCandidate();
    QVERIFY(next.first != 0);
    QVERIFY(hint->text().contains(QString::number(next.first)));
    w.undoStack()->undo();
    QCOMPARE(w.currentCandidate(), (QPair<qint64, qint64>(0, 0)));
    QVERIFY2(hint->text().contains("changed"), qPrintable(hint->text()));
    QVERIFY(!w.acceptCandidate());  // nothing stale to accept
    QVERIFY(w.nextCandidate());
    QVERIFY(hint->text().contains("look alike"));
  }

  // Dragging sequences over a tile lights it as the drop target; leaving turns it off.
  void dragOverATileLightsIt() {
    ProjectSession wSession;
    Workbench w(&wSession);
    w.resize(900, 600);
    show(w);
    const QString path = freshProject();
    QVERIFY(openIn(w, path));
    select(w, {0});
    std::unique_ptr<QMimeData> mime(w.sequenceModel()->mimeData({w.sequenceModel()->index(0)}));
    QVERIFY(mime);
    const QModelIndex tile = w.clusterProxy()->index(1, 0);
    const QRect r = w.clusterView()->visualRect(tile);
    auto green = [&] {
      const QImage img = w.clusterView()->viewport()->grab(r).toImage();
      int n = 0;
      for (int y = 0; y < img.height(); ++y)
        for (int x = 0; x < img.width(); ++x) {
          const QColor c = img.pixelColor(x, y);
          n += c.green() > 150 && c.red() < 70 && c.blue() < 110 && c.green() - c.red() > 100;
        }
      return n;
    };
    const int before = green();
    QDragEnterEvent enter(r.center(), Qt::MoveAction, mime.get(), Qt::LeftButton, Qt::NoModifier);
    QApplication::sendEvent(w.clusterView()->viewport(), &enter);
    QDragMoveEvent move(r.center(), Qt::MoveAction, mime.get(), Qt::LeftButton, Qt::NoModifier);
    QApplication::sendEvent(w.clusterView()->viewport(), &move);
    QTRY_VERIFY(green() > before + 200);
    QDragLeaveEvent leave;
    QApplication::sendEvent(w.clusterView()->viewport(), &leave);
    QTRY_COMPARE(green(), before);
    // And the drop itself arrives: the sequence moves to that tile's cluster.
    const qint64 seq = w.sequenceModel()->index(0).data(IdRole).toLongLong();
    const qint64 target = tile.data(IdRole).toLongLong();
    QApplication::sendEvent(w.clusterView()->viewport(), &enter);
    QApplication::sendEvent(w.clusterView()->viewport(), &move);
    QSignalSpy said(&w, &Workbench::statusMessage);
    QDropEvent drop(r.center(), Qt::MoveAction, mime.get(), Qt::LeftButton, Qt::NoModifier);
    QApplication::sendEvent(w.clusterView()->viewport(), &drop);
    QTRY_COMPARE(count(path, "SELECT cluster_id FROM cluster_members WHERE sequence_id = " + std::to_string(seq)),
                 target);
    QTRY_COMPARE(green(), before);  // unlit after the drop
    // The status bar names the move and its target (a drop changes little on screen otherwise).
    QTRY_VERIFY(!said.isEmpty());
    QCOMPARE(said.last().at(0).toString(), QStringLiteral("Move 1 sequence to #%1: done (Ctrl+Z undoes it).").arg(target));
  }

  void suggestionsDialogDrawsEveryTileBeforeItCanBeConfirmed() {
    ProjectSession wSession;
    Workbench w(&wSession);
    w.resize(300, 300);  // a small grid: most suggested clusters were never scrolled past
    show(w);
    QString path = freshProject();
    embedAndCluster(path, 12);
    QVERIFY(openIn(w, path));
    QVERIFY(w.createClass("branching coral"));
    QVERIFY(w.createClass("sand"));
    select(w, {0});
    QVERIFY(w.assignSelected(0));
    select(w, {1});
    QVERIFY(w.assignSelected(1));
    // Two clusters in each class: the classes' own spread is the yardstick.
    select(w, {2});
    QVERIFY(w.assignSelected(0));
    select(w, {3});
    QVERIFY(w.assignSelected(1));
    QSet<qint64> noFit;
    const auto page = w.suggestionPage(24, &noFit);
    QVERIFY(page.size() >= 2);
    const qint64 journal = count(path, "SELECT count(*) FROM journal");
    // Looks at the open dialog, then runs `act` on it (close it, or click and confirm). What it saw
    // is checked after the dialog is gone, so a failed check never leaves a modal dialog open.
    struct Seen {
      bool looked = false, disabledWhileLoading = false, allDrawn = false, marksRight = true;
      int marked = 0;
      QString status;
    };
    auto watch = [&w, &noFit](Seen& seen, std::function<void(QDialog*, QListWidget*)> act) {
      QTimer::singleShot(0, &w, [&seen, &noFit, act] {
        QDialog* dlg = nullptr;
        for (QWidget* t : QApplication::topLevelWidgets())
          if (t->objectName() == QLatin1String("suggestionsDialog")) dlg = qobject_cast<QDialog*>(t);
        if (!dlg) return;
        auto* box = dlg->findChild<QDialogButtonBox*>();
        auto* list = dlg->findChild<QListWidget*>();
        QPushButton* confirm = box->button(QDialogButtonBox::Ok);
        // Until the loader has delivered every tile's patches, Confirm stays off: the dialog opened
        // with tiles not yet decoded (the small grid never painted them), so it starts disabled.
        seen.disabledWhileLoading = !confirm->isEnabled();
        for (int i = 0; i < 200 && !confirm->isEnabled(); ++i) QTest::qWait(25);
        seen.allDrawn = confirm->isEnabled();
        for (int i = 0; i < list->count(); ++i) {
          const QImage icon = list->item(i)->icon().pixmap(96, 96).toImage();
          // The top-left patch is drawn (not the dark placeholder colour).
          seen.allDrawn = seen.allDrawn && icon.pixelColor(24, 24) != QColor(40, 60, 75);
          // Tiles no existing class fits, and only those, start as "none (class ?)".
          const qint64 cluster = list->item(i)->data(Qt::UserRole).toLongLong();
          const bool unfit = noFit.contains(cluster);
          seen.marksRight = seen.marksRight && list->item(i)->text().contains(QStringLiteral("none (")) == unfit &&
                            list->item(i)->text().contains(QStringLiteral(" ?")) == unfit;
          seen.marked += unfit;
        }
        seen.status = dlg->findChild<QLabel*>(QStringLiteral("suggestionsStatus"))->text();
        seen.looked = true;
        act(dlg, list);
      });
    };
    Seen first;
    watch(first, [](QDialog* dlg, QListWidget*) { dlg->reject(); });
    w.showSuggestions();
    QVERIFY(first.looked);
    QVERIFY(first.disabledWhileLoading);
    QVERIFY(first.allDrawn);
    QVERIFY(first.marksRight);
    QVERIFY(first.status.contains("Clicking a tile"));
    qInfo("suggestions page: %d tiles, %d marked as fitting no existing class", int(page.size()), first.marked);
    QCOMPARE(count(path, "SELECT count(*) FROM journal"), journal);  // Esc: nothing changed
    // This project's page has tiles of both kinds (so the rest of the test means something).
    QVERIFY(first.marked >= 2);
    QVERIFY(first.marked < page.size());
    QVERIFY(first.status.contains(QStringLiteral("%1 tile(s) marked ?").arg(first.marked)));
    // Enter confirms the tiles that fit and leaves the "?" ones without a class, except the one
    // clicked: a click on a "?" tile takes its suggestion.
    qint64 clicked = 0, clickedClass = 0;
    Seen second;
    watch(second, [&clicked, &clickedClass, &noFit](QDialog* dlg, QListWidget* list) {
      for (int i = 0; i < list->count() && !clicked; ++i)
        if (noFit.contains(list->item(i)->data(Qt::UserRole).toLongLong())) {
          QListWidgetItem* item = list->item(i);
          list->scrollToItem(item);
          QTest::mouseClick(list->viewport(), Qt::LeftButton, {}, list->visualItemRect(item).center());
          clicked = item->data(Qt::UserRole).toLongLong();
          clickedClass = item->data(Qt::UserRole + 1).toLongLong();
        }
      dlg->accept();
    });
    const qint64 assignsBefore = count(path, "SELECT count(*) FROM journal WHERE kind = 'assign' AND undone = 0");
    QSignalSpy said(&w, &Workbench::statusMessage);
    w.showSuggestions();
    QVERIFY(second.looked);
    QVERIFY(clicked);
    // The status bar says what the page did.
    for (const auto& m : said) qInfo("status: %s", qPrintable(m.at(0).toString()));
    QVERIFY(!said.isEmpty());
    QVERIFY2(said.last().at(0).toString().contains(QStringLiteral("%1 tile(s) left without a class").arg(first.marked - 1)),
             qPrintable(said.last().at(0).toString()));
    // The confirmed page is one journal entry: after a reload one undo takes back all of it.
    QCOMPARE(count(path, "SELECT count(*) FROM journal WHERE kind = 'assign' AND undone = 0"), assignsBefore + 1);
    for (const auto& [cluster, suggested] : page) {
      const qint64 cls = count(path, "SELECT coalesce(class_id, 0) FROM clusters WHERE id = " + std::to_string(cluster));
      if (cluster == clicked) {
        QCOMPARE(clickedClass, suggested);  // the click took the suggestion
        QCOMPARE(cls, suggested);
      } else if (noFit.contains(cluster)) {
        QCOMPARE(cls, qint64(0));  // left without a class
      } else {
        QCOMPARE(cls, suggested);
      }
    }
  }
};

QTEST_MAIN(WorkbenchViewTest)
#include "workbench_view_test.moc"
