// QtTest of the merge workbench: models under QAbstractItemModelTester, edits by keyboard, undo and
// redo against the database, history after reopening, a failing edit.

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

class WorkbenchTest : public test::WorkbenchFixture {
  Q_OBJECT

 private Q_SLOTS:
  void initTestCase() { setUp(); }

  // A one-patch sequence (e.g. an imported CoralNet point) is drawn as one thumbnail, not three
  // copies of it; a longer one shows first, middle and last.
  void singlePatchSequencesAreDrawnOnce() {
    ThumbnailLoader loader;  // no project: every thumbnail is the placeholder colour
    SequenceDelegate delegate(&loader);
    QStandardItemModel model;
    auto* one = new QStandardItem(QStringLiteral("seq 1 · 1 patch"));
    one->setData(QVariantList{QVariant::fromValue<qint64>(11)}, PatchIdsRole);
    one->setData(1, SlotsRole);
    auto* three = new QStandardItem(QStringLiteral("seq 2 · 5 patches"));
    QVariantList ids;
    for (qint64 i = 20; i < 25; ++i) ids << QVariant::fromValue<qint64>(i);
    three->setData(ids, PatchIdsRole);
    three->setData(3, SlotsRole);
    model.appendRow(one);
    model.appendRow(three);
    const QColor placeholder(40, 60, 75);
    auto slotsDrawn = [&](int row) {
      QImage img(240, 96, QImage::Format_RGB32);
      img.fill(Qt::white);
      QPainter p(&img);
      QStyleOptionViewItem option;
      option.rect = QRect(0, 0, 240, 96);
      option.palette = QApplication::palette();
      delegate.paint(&p, option, model.index(row, 0));
      p.end();
      int n = 0;
      for (int slot = 0; slot < 3; ++slot) n += img.pixelColor(6 + slot * 72 + 35, 4 + 35) == placeholder;
      return n;
    };
    QCOMPARE(slotsDrawn(0), 1);
    QCOMPARE(slotsDrawn(1), 3);
    QVERIFY(delegate.sizeHint(QStyleOptionViewItem(), model.index(0, 0)).width() <
            delegate.sizeHint(QStyleOptionViewItem(), model.index(1, 0)).width());
  }

  void modelsPassTheTesterAndLoad() {
    ProjectSession wSession;
    Workbench w(&wSession);
    QAbstractItemModelTester t1(w.clusterModel(), QAbstractItemModelTester::FailureReportingMode::QtTest);
    QAbstractItemModelTester t2(w.clusterProxy(), QAbstractItemModelTester::FailureReportingMode::QtTest);
    QAbstractItemModelTester t3(w.sequenceModel(), QAbstractItemModelTester::FailureReportingMode::QtTest);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    QCOMPARE(w.clusterModel()->rowCount(), 8);
    select(w, {0});
    QVERIFY(w.sequenceModel()->rowCount() > 0);
    QCOMPARE(qint64(w.sequenceModel()->rowCount()),
             w.clusterProxy()->index(0, 0).data(SizeRole).toLongLong());
    // Tiles are as wide as the widest sequence of the list needs: 1-3 thumbnails.
    {
      int widest = 1;
      for (int r = 0; r < w.sequenceModel()->rowCount(); ++r)
        widest = std::max(widest, std::min(3, w.sequenceModel()->index(r, 0).data(SizeRole).toInt()));
      QCOMPARE(w.sequenceModel()->index(0, 0).data(SlotsRole).toInt(), widest);
    }
    // Largest first.
    QVERIFY(w.clusterProxy()->index(0, 0).data(SizeRole).toLongLong() >= w.clusterProxy()->index(7, 0).data(SizeRole).toLongLong());
    // Edits in these models run the tester on row signals too.
    select(w, {0, 1});
    QVERIFY(w.mergeSelected());
    QCOMPARE(w.clusterModel()->rowCount(), 7);
    w.undoStack()->undo();
    QCOMPARE(w.clusterModel()->rowCount(), 8);
  }

  // Two windows (two GUIs: each Workbench has its own connection) on one project: an edit chosen on
  // a stale view is refused with a message and the view reloads; undo never undoes the other
  // window's edit behind the person's back; idle windows pick up the other's edits within a second;
  // a clustering made current elsewhere is shown; every edit that was applied is in the project.
  void twoWindowsOnOneProject() {
    QString path = freshProject();
    ProjectSession aSession; ProjectSession bSession;
    Workbench a(&aSession), b(&bSession);
    QVERIFY(openIn(a, path));
    QVERIFY(openIn(b, path));
    QCOMPARE(b.clusterModel()->rowCount(), 8);
    select(a, {0, 1});
    QVERIFY(a.mergeSelected());
    QCOMPARE(a.clusterModel()->rowCount(), 7);
    // B still shows 8 clusters; its merge of two of them is refused and B reloads.
    select(b, {2, 3});
    QVERIFY(!b.mergeSelected());
    QVERIFY2(b.lastError().contains("changed by another window"), qPrintable(b.lastError()));
    QCOMPARE(b.clusterModel()->rowCount(), 7);
    QCOMPARE(count(path, "SELECT count(*) FROM clusters"), 7);
    // Now B's view is current: its edit applies.
    select(b, {0, 1});
    QVERIFY2(b.mergeSelected(), qPrintable(b.lastError()));
    QCOMPARE(count(path, "SELECT count(*) FROM clusters"), 6);
    QCOMPARE(count(path, "SELECT count(*) FROM journal WHERE undone = 0"), 2);
    // A is stale again: Undo in A must not undo B's merge silently.
    QSignalSpy errors(&a, &Workbench::errorOccurred);
    a.undoStack()->undo();
    QVERIFY(errors.count() >= 1);
    QCOMPARE(count(path, "SELECT count(*) FROM journal WHERE undone = 0"), 2);
    QCOMPARE(count(path, "SELECT count(*) FROM clusters"), 6);
    QTRY_COMPARE(a.clusterModel()->rowCount(), 6);  // the deferred reload
    QCOMPARE(a.undoStack()->index(), 2);            // the shared history, both merges
    // An idle window follows the other's edits by itself (1 s poll).
    select(a, {0, 1});
    QVERIFY(a.mergeSelected());
    QTRY_COMPARE_WITH_TIMEOUT(b.clusterModel()->rowCount(), 5, 5000);
    // A clustering made current by another program (the CLI re-clustering) is shown, and said so.
    QSignalSpy said(&a, &Workbench::statusMessage);
    {
      auto p = Project::open(path.toStdString());
      std::vector<std::int64_t> seqs;
      std::vector<int> labels;
      auto& q = p->db().prepare("SELECT id FROM sequences ORDER BY id");
      while (q.step()) {
        seqs.push_back(q.int64(0));
        labels.push_back(static_cast<int>(seqs.size() % 3));
      }
      q.reset();
      saveClustering(*p, 0, Json::object(), seqs, labels, {});
    }
    QTRY_COMPARE_WITH_TIMEOUT(a.clusterModel()->rowCount(), 3, 5000);
    QTRY_COMPARE_WITH_TIMEOUT(b.clusterModel()->rowCount(), 3, 5000);
    QTest::qWait(1500);  // a later poll (a checkpoint moves data_version too) must not replace the message
    QVERIFY(!said.isEmpty());
    QVERIFY2(said.last().at(0).toString().contains("made a new clustering current"), qPrintable(said.last().at(0).toString()));
    // The old clustering keeps all three merges.
    QCOMPARE(count(path, "SELECT count(*) FROM journal j JOIN clusterings c ON c.id = j.clustering_id "
                         "WHERE c.is_current = 0 AND j.undone = 0 AND j.kind = 'merge'"), 3);
  }

  void keyboardMergeUndoRedoMatchTheDatabase() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    select(w, {0, 1, 2});
    qint64 target = w.clusterProxy()->index(0, 0).data(IdRole).toLongLong();
    qint64 merged = 0;
    for (int r = 0; r < 3; ++r) merged += w.clusterProxy()->index(r, 0).data(SizeRole).toLongLong();
    w.clusterView()->setFocus();
    QTest::keyClick(w.clusterView(), Qt::Key_M);
    QCOMPARE(w.clusterModel()->rowCount(), 6);
    QCOMPARE(count(path, "SELECT count(*) FROM clusters"), 6);
    QCOMPARE(count(path, "SELECT count(*) FROM cluster_members WHERE cluster_id = " + std::to_string(target)), merged);
    QTest::keyClick(w.clusterView(), Qt::Key_Z, Qt::ControlModifier);
    QCOMPARE(w.clusterModel()->rowCount(), 8);
    QCOMPARE(count(path, "SELECT count(*) FROM clusters"), 8);
    QCOMPARE(count(path, "SELECT count(*) FROM journal WHERE undone = 1"), 1);
    QTest::keyClick(w.clusterView(), Qt::Key_Z, Qt::ControlModifier | Qt::ShiftModifier);
    QCOMPARE(w.clusterModel()->rowCount(), 6);
    QCOMPARE(count(path, "SELECT count(*) FROM journal WHERE undone = 0"), 1);
  }

  void classesAssignReviewAndTheNextLoop() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    QVERIFY(w.createClass("branching coral"));
    QVERIFY(w.createClass("sand"));
    QCOMPARE(count(path, "SELECT count(*) FROM classes"), 2);
    w.clusterView()->setFocus();
    select(w, {0});
    qint64 first = w.clusterProxy()->index(0, 0).data(IdRole).toLongLong();
    QTest::keyClick(w.clusterView(), Qt::Key_2);  // assign "sand"
    QCOMPARE(count(path, "SELECT count(*) FROM clusters c JOIN classes k ON k.id = c.class_id WHERE k.name = 'sand' AND c.id = " + std::to_string(first)), 1);
    // Return or a digit in the filter or sort drop-down belong to it, not to the grid.
    const qint64 journal = count(path, "SELECT count(*) FROM journal");
    for (const char* name : {"clusterFilter", "clusterSort"}) {
      auto* combo = w.findChild<QComboBox*>(QString::fromLatin1(name));
      QVERIFY(combo);
      combo->setFocus();
      QTest::keyClick(combo, Qt::Key_Return);
      QTest::keyClick(combo, Qt::Key_1);
      // With its list open (a popup of its own), Return picks the entry and nothing else.
      const int entry = combo->currentIndex();
      combo->showPopup();
      QTRY_VERIFY(combo->view()->isVisible());
      QTest::keyClick(combo->view(), Qt::Key_Return);
      QTRY_VERIFY(!combo->view()->isVisible());
      combo->setCurrentIndex(entry);
      QCOMPARE(count(path, "SELECT reviewed FROM clusters WHERE id = " + std::to_string(first)), 0);
      QCOMPARE(count(path, "SELECT count(*) FROM journal"), journal);  // no edit
      QVERIFY(w.selectedClusters().size() == 1 && w.selectedClusters()[0] == first);
    }
    w.clusterView()->setFocus();
    QTest::keyClick(w.clusterView(), Qt::Key_Return);  // reviewed, go to the next
    QCOMPARE(count(path, "SELECT reviewed FROM clusters WHERE id = " + std::to_string(first)), 1);
    QVERIFY(w.selectedClusters().size() == 1 && w.selectedClusters()[0] != first);
    QTest::keyClick(w.clusterView(), Qt::Key_1);
    QTest::keyClick(w.clusterView(), Qt::Key_Return);
    QCOMPARE(w.progress().reviewed, 2);
    QVERIFY(w.progress().covered > 0);
    QCOMPARE(w.progress().classes, 2);
    // 0 clears; undo restores.
    select(w, {0});
    qint64 id = w.selectedClusters()[0];
    qint64 before = count(path, "SELECT coalesce(class_id, 0) FROM clusters WHERE id = " + std::to_string(id));
    QTest::keyClick(w.clusterView(), Qt::Key_0);
    QCOMPARE(count(path, "SELECT coalesce(class_id, 0) FROM clusters WHERE id = " + std::to_string(id)), 0);
    w.undoStack()->undo();
    QCOMPARE(count(path, "SELECT coalesce(class_id, 0) FROM clusters WHERE id = " + std::to_string(id)), before);
    // A key without a class refuses politely.
    QVERIFY(!w.assignSelected(7));
    QVERIFY(w.lastError().contains("no class 8"));
    // The header count follows the filter.
    auto* label = w.findChild<QLabel*>(QStringLiteral("sessionProgress"));
    QVERIFY(label);
    QVERIFY(!label->text().contains("shown"));
    auto* filter = w.findChild<QComboBox*>(QStringLiteral("clusterFilter"));
    filter->setCurrentIndex(3);  // With class
    const int shown = w.clusterProxy()->rowCount();
    QVERIFY(shown > 0 && shown < w.clusterModel()->rowCount());
    QVERIFY2(label->text().startsWith(QStringLiteral("%1 of %2 clusters shown").arg(shown).arg(w.clusterModel()->rowCount())),
             qPrintable(label->text()));
    filter->setCurrentIndex(0);
    QVERIFY(!label->text().contains("shown"));
  }

  // In a filtered view the next cluster is the next one still in the view: Return in "Not reviewed"
  // must not skip one, and a digit in "Without class" must leave the next cluster selected.
  void keyboardLoopInFilteredViews() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    QVERIFY(w.createClass("coral"));
    auto* filter = w.findChild<QComboBox*>(QStringLiteral("clusterFilter"));
    QVERIFY(filter);
    auto idsShown = [&] {
      QVector<qint64> ids;
      for (int r = 0; r < w.clusterProxy()->rowCount(); ++r) ids << w.clusterProxy()->index(r, 0).data(IdRole).toLongLong();
      return ids;
    };
    filter->setCurrentIndex(1);  // Not reviewed
    QVector<qint64> order = idsShown();
    QVERIFY(order.size() >= 4);
    w.clusterView()->setFocus();
    select(w, {0});
    for (int k = 0; k < 3; ++k) {
      QCOMPARE(w.selectedClusters().size(), size_t(1));
      QCOMPARE(w.selectedClusters()[0], order[k]);
      QTest::keyClick(w.clusterView(), Qt::Key_Return);
      QCOMPARE(count(path, "SELECT reviewed FROM clusters WHERE id = " + std::to_string(order[k])), 1);
    }
    QCOMPARE(w.selectedClusters().size(), size_t(1));
    QCOMPARE(w.selectedClusters()[0], order[3]);  // none skipped
    // Shift+Right extends from the cluster the loop moved to, not from the tile clicked first.
    QTest::keyClick(w.clusterView(), Qt::Key_Right, Qt::ShiftModifier);
    {
      auto sel = w.selectedClusters();
      std::sort(sel.begin(), sel.end());
      std::vector<std::int64_t> want{order[3], order[4]};
      std::sort(want.begin(), want.end());
      QCOMPARE(sel, want);
    }
    select(w, {w.clusterProxy()->mapFromSource(w.clusterModel()->index(w.clusterModel()->rowOf(order[3]))).row()});
    filter->setCurrentIndex(2);  // Without class
    order = idsShown();
    QVERIFY(order.size() >= 3);
    w.clusterView()->setFocus();
    select(w, {0});
    for (int k = 0; k < 3; ++k) {
      QCOMPARE(w.selectedClusters().size(), size_t(1));
      QCOMPARE(w.selectedClusters()[0], order[k]);
      QTest::keyClick(w.clusterView(), Qt::Key_1);
      QVERIFY2(w.lastError().isEmpty(), qPrintable(w.lastError()));
      QCOMPARE(count(path, "SELECT count(*) FROM clusters WHERE class_id IS NOT NULL AND id = " + std::to_string(order[k])), 1);
    }
    // Undo selects and shows the cluster it changed (it comes back into the view).
    filter->setCurrentIndex(0);
    select(w, {0});
    w.undoStack()->undo();
    QCOMPARE(count(path, "SELECT count(*) FROM clusters WHERE class_id IS NOT NULL AND id = " + std::to_string(order[2])), 0);
    QCOMPARE(w.selectedClusters().size(), size_t(1));
    QCOMPARE(w.selectedClusters()[0], order[2]);
    // Redo selects it too, and scrolls to it from wherever the person scrolled meanwhile.
    w.resize(260, 260);  // a small grid: the cluster is out of sight at the bottom
    QTest::qWait(20);
    select(w, {w.clusterProxy()->rowCount() - 1});
    w.clusterView()->scrollToBottom();
    w.undoStack()->redo();
    QCOMPARE(count(path, "SELECT count(*) FROM clusters WHERE class_id IS NOT NULL AND id = " + std::to_string(order[2])), 1);
    QCOMPARE(w.selectedClusters().size(), size_t(1));
    QCOMPARE(w.selectedClusters()[0], order[2]);
    const QModelIndex shown = w.clusterProxy()->mapFromSource(w.clusterModel()->index(w.clusterModel()->rowOf(order[2])));
    QVERIFY(w.clusterView()->viewport()->rect().intersects(w.clusterView()->visualRect(shown)));
  }

  // The same loop in the other filters an edit can take a cluster out of: "With class" (0 clears),
  // "Class: X" (another class's digit) and "Discarded" (J restores). Each key acts on the selected
  // cluster and leaves the next one still in the view selected, none skipped.
  void keyboardLoopInEveryFilter() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    QVERIFY(w.createClass("coral"));
    QVERIFY(w.createClass("sand"));
    const int n = w.clusterModel()->rowCount();
    QVERIFY(n >= 8);
    // Clusters 0-3 coral, 4-7 discarded.
    select(w, {0, 1, 2, 3});
    QVERIFY(w.assignSelected(0));
    select(w, {4, 5, 6, 7});
    QVERIFY(w.toggleJunkSelected());
    auto* filter = w.findChild<QComboBox*>(QStringLiteral("clusterFilter"));
    auto idsShown = [&] {
      QVector<qint64> ids;
      for (int r = 0; r < w.clusterProxy()->rowCount(); ++r) ids << w.clusterProxy()->index(r, 0).data(IdRole).toLongLong();
      return ids;
    };
    auto loop = [&](const QString& entry, Qt::Key key, const std::string& leftView) {
      const int at = filter->findText(entry);
      QVERIFY2(at >= 0, qPrintable(entry));
      filter->setCurrentIndex(at);
      const QVector<qint64> order = idsShown();
      QVERIFY2(order.size() >= 3, qPrintable(entry));
      w.clusterView()->setFocus();
      select(w, {0});
      for (int k = 0; k < 2; ++k) {
        QCOMPARE(w.selectedClusters().size(), size_t(1));
        QCOMPARE(w.selectedClusters()[0], order[k]);
        QTest::keyClick(w.clusterView(), key);
        QVERIFY2(w.lastError().isEmpty(), qPrintable(w.lastError()));
        QCOMPARE(count(path, "SELECT count(*) FROM clusters WHERE " + leftView + " AND id = " + std::to_string(order[k])), 1);
      }
      QCOMPARE(w.selectedClusters().size(), size_t(1));
      QCOMPARE(w.selectedClusters()[0], order[2]);  // none skipped
    };
    loop(QStringLiteral("Class: coral"), Qt::Key_2, "class_id = (SELECT id FROM classes WHERE name = 'sand')");
    filter->setCurrentIndex(0);
    loop(QStringLiteral("Discarded"), Qt::Key_J, "junk = 0");
    filter->setCurrentIndex(0);
    const int withClass = filter->findText(QStringLiteral("With class"));
    QVERIFY(withClass >= 0);
    loop(filter->itemText(withClass), Qt::Key_0, "class_id IS NULL");
  }

  // The split preview draws every tile: a window that has painted nothing yet (so no thumbnail is
  // cached) opens the preview with placeholders, and each is replaced as its thumbnail arrives.
  void splitPreviewDrawsEveryTile() {
    ProjectSession wSession;
    Workbench w(&wSession);  // never shown: nothing painted, nothing cached
    QString path = freshProject();
    embedAndCluster(path, 4);
    QVERIFY(openIn(w, path));
    select(w, {0});
    bool sawPlaceholder = false, allDrawn = false;
    auto placeholders = [](const QLabel* strip, int tiles) {
      const QImage img = strip->pixmap(Qt::ReturnByValue).toImage();
      int n = 0;
      for (int i = 0; i < tiles; ++i)
        n += img.pixelColor((i % 4) * 66 + 32, (i / 4) * 66 + 32) == QColor(40, 60, 75);
      return n;
    };
    QTimer::singleShot(0, [&] {
      QWidget* dlg = QApplication::activeModalWidget();
      QVERIFY(dlg);
      auto* strip = dlg->findChild<QLabel*>(QStringLiteral("splitGroup1"));
      QVERIFY(strip);
      const int tiles = std::min(12, (strip->pixmap(Qt::ReturnByValue).height() / 66) * 4);
      sawPlaceholder = placeholders(strip, tiles) > 0;
      allDrawn = QTest::qWaitFor([&] { return placeholders(strip, tiles) == 0; }, 10000);
      dlg->findChild<QDialogButtonBox*>()->button(QDialogButtonBox::Ok)->click();
    });
    QVERIFY2(w.splitSelected(2, true), qPrintable(w.lastError()));
    QVERIFY(sawPlaceholder);  // the case the bug was about: not decoded when the dialog opened
    QVERIFY(allDrawn);
  }

  // After a split or N the sequence pane lists exactly the members of the selected clusters, the new
  // cluster is selected, and the status bar says which it is.
  void sequencePaneFollowsSplitAndMove() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    embedAndCluster(path, 4);
    QVERIFY(openIn(w, path));
    QSignalSpy status(&w, &Workbench::statusMessage);
    auto paneMatchesSelection = [&] {
      std::set<qint64> pane, members;
      for (int r = 0; r < w.sequenceModel()->rowCount(); ++r)
        pane.insert(w.sequenceModel()->index(r).data(IdRole).toLongLong());
      for (qint64 c : w.selectedClusters()) {
        Database db(path.toStdString(), OpenMode::ReadOnly);
        auto& q = db.prepare("SELECT sequence_id FROM cluster_members WHERE cluster_id = ?");
        q.bind(1, static_cast<std::int64_t>(c));
        while (q.step()) members.insert(q.int64(0));
        q.reset();
      }
      return !pane.empty() && pane == members;
    };
    select(w, {0});
    const qint64 big = w.selectedClusters()[0];
    QVERIFY2(w.splitSelected(2, false), qPrintable(w.lastError()));
    QCOMPARE(w.selectedClusters().size(), size_t(2));
    QVERIFY(paneMatchesSelection());
    QVERIFY(!status.isEmpty());
    QVERIFY2(status.last().at(0).toString().contains(QStringLiteral("Split")), qPrintable(status.last().at(0).toString()));
    // The message shows in the banner above the grid, not only in the main window's status bar.
    QVERIFY(w.messageBanner()->isVisible() && w.messageBanner()->isFresh());
    QCOMPARE(w.messageBanner()->text(), status.last().at(0).toString());
    QVERIFY(w.messageBanner()->mapTo(&w, QPoint(0, 0)).y() < w.clusterView()->mapTo(&w, QPoint(0, 0)).y());
    // N on two sequences of the first part.
    select(w, {w.clusterProxy()->mapFromSource(w.clusterModel()->index(w.clusterModel()->rowOf(big))).row()});
    QVERIFY(w.sequenceModel()->rowCount() >= 2);
    QItemSelection sel;
    sel.select(w.sequenceModel()->index(0), w.sequenceModel()->index(1));
    w.sequenceView()->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
    const QVector<qint64> moved = w.selectedSequences();
    QVERIFY(w.moveSelectedSequencesToNewCluster());
    const qint64 fresh = count(path, "SELECT cluster_id FROM cluster_members WHERE clustering_id = (SELECT id FROM clusterings "
                                     "WHERE is_current = 1) AND sequence_id = " + std::to_string(moved[0]));
    QVERIFY(std::find(w.selectedClusters().begin(), w.selectedClusters().end(), fresh) != w.selectedClusters().end());
    QVERIFY(paneMatchesSelection());
    QVERIFY2(status.last().at(0).toString().contains(QStringLiteral("new cluster #%1,").arg(fresh)),
             qPrintable(status.last().at(0).toString() + QStringLiteral(" / expected #%1").arg(fresh)));
    // An undo says what came back; the next edit (a merge) says what it did in its place, so the
    // line above the grid never goes on naming the undo.
    w.undoStack()->undo();
    QVERIFY2(status.last().at(0).toString().startsWith(QStringLiteral("Undone:")), qPrintable(status.last().at(0).toString()));
    select(w, {0, 1});
    QVERIFY2(w.mergeSelected(), qPrintable(w.lastError()));
    QVERIFY2(status.last().at(0).toString().startsWith(QStringLiteral("Merge")) &&
                 status.last().at(0).toString().endsWith(QStringLiteral(": done (Ctrl+Z undoes it).")),
             qPrintable(status.last().at(0).toString()));
    QCOMPARE(w.messageBanner()->text(), status.last().at(0).toString());
  }

  // T asks for the target among the clusters with no default (Enter by reflex moved sequences into
  // cluster #1 before); X says what it did.
  void moveToClusterHasNoDefaultAndNotSameSaysSo() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    select(w, {0});
    QItemSelection sel;
    sel.select(w.sequenceModel()->index(0), w.sequenceModel()->index(0));
    w.sequenceView()->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
    const qint64 seq = w.selectedSequences().value(0);
    const qint64 from = w.selectedClusters()[0];
    auto* moveTo = w.findChild<QAction*>(QStringLiteral("move_to"));
    QVERIFY(moveTo);
    auto answer = [](int pick) {
      QTimer::singleShot(0, [pick] {
        auto* dlg = qobject_cast<QInputDialog*>(QApplication::activeModalWidget());
        QVERIFY(dlg);
        QVERIFY(dlg->comboBoxItems().size() > 2);
        QVERIFY(dlg->comboBoxItems().at(0).contains("choose"));
        if (pick > 0) dlg->setTextValue(dlg->comboBoxItems().at(pick));
        dlg->accept();  // Enter
      });
    };
    const qint64 journal = count(path, "SELECT count(*) FROM journal");
    answer(0);
    moveTo->trigger();
    QCOMPARE(count(path, "SELECT count(*) FROM journal"), journal);  // nothing moved
    QVERIFY2(w.lastError().contains("nothing was moved"), qPrintable(w.lastError()));
    answer(2);  // the second cluster of the overview
    const qint64 target = w.clusterProxy()->index(1, 0).data(IdRole).toLongLong();
    QVERIFY(target != from);
    moveTo->trigger();
    QCOMPARE(count(path, "SELECT cluster_id FROM cluster_members WHERE sequence_id = " + std::to_string(seq)), target);
    QSignalSpy status(&w, &Workbench::statusMessage);
    select(w, {0, 1});
    QVERIFY(w.markSelectedNotSame());
    QVERIFY(!status.isEmpty());
    QVERIFY2(status.last().at(0).toString().contains("not the same"), qPrintable(status.last().at(0).toString()));
  }

  // The grid keeps its order while the person edits (a merge used to re-sort it live); F5 re-sorts.
  // Changing the filter or the search keeps the selected clusters that stay in the view selected
  // and on screen; one that leaves the view is simply no longer selected.
  void filterAndSearchKeepTheSelection() {
    ProjectSession wSession;
    Workbench w(&wSession);
    w.resize(420, 420);  // a small grid: not every tile fits
    show(w);
    QString path = freshProject();
    embedAndCluster(path, 24);
    QVERIFY(openIn(w, path));
    select(w, {w.clusterProxy()->rowCount() - 1});
    const qint64 picked = w.selectedClusters()[0];
    w.clusterView()->verticalScrollBar()->setValue(0);  // the person scrolled back up
    QApplication::processEvents();
    QVERIFY(!w.clusterView()->viewport()->rect().intersects(w.clusterView()->visualRect(w.clusterView()->currentIndex())));
    auto* filter = w.findChild<QComboBox*>(QStringLiteral("clusterFilter"));
    QVERIFY(filter);
    filter->setCurrentIndex(1);  // Not reviewed: every cluster still is
    QCOMPARE(w.selectedClusters().size(), size_t(1));
    QCOMPARE(w.selectedClusters()[0], picked);
    const QModelIndex at = w.clusterView()->currentIndex();
    QVERIFY(w.clusterView()->viewport()->rect().intersects(w.clusterView()->visualRect(at)));
    auto* search = w.findChild<QLineEdit*>();
    QVERIFY(search);
    search->setText(QStringLiteral("#%1").arg(picked));  // a search the picked cluster matches
    QVERIFY(std::find(w.selectedClusters().begin(), w.selectedClusters().end(), picked) != w.selectedClusters().end());
    search->setText(QStringLiteral("no cluster is called this"));
    QVERIFY(w.selectedClusters().empty());
    search->clear();
    filter->setCurrentIndex(0);
  }

  void orderIsKeptUntilResort() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    auto idsShown = [&] {
      QVector<qint64> ids;
      for (int r = 0; r < w.clusterProxy()->rowCount(); ++r) ids << w.clusterProxy()->index(r, 0).data(IdRole).toLongLong();
      return ids;
    };
    const QVector<qint64> before = idsShown();  // largest first
    // Merge the two smallest: the result is larger than the first, and stays where its target was.
    const int n = before.size();
    select(w, {n - 2, n - 1});
    QVERIFY(w.mergeSelected());
    const qint64 merged = w.selectedClusters().at(0);
    QVector<qint64> after = idsShown();
    QCOMPARE(after.size(), n - 1);
    QVector<qint64> expected = before;
    expected.removeAll(merged == before[n - 2] ? before[n - 1] : before[n - 2]);
    QCOMPARE(after, expected);
    auto* label = w.findChild<QLabel*>(QStringLiteral("sessionProgress"));
    QVERIFY2(label->text().contains("F5 re-sorts"), qPrintable(label->text()));
    // F5: the merged cluster, now the largest, goes first.
    w.clusterView()->setFocus();
    QTest::keyClick(w.clusterView(), Qt::Key_F5);
    QCOMPARE(idsShown().first(), merged);
    QVERIFY(!label->text().contains("F5 re-sorts"));
    // A class label does not move a tile in the class order either, until F5.
    QVERIFY(w.createClass("zz last"));
    auto* sortBox = w.findChild<QComboBox*>(QStringLiteral("clusterSort"));
    sortBox->setCurrentIndex(3);  // by class
    const QVector<qint64> byClass = idsShown();
    select(w, {0});
    QVERIFY(w.assignSelected(0));
    QCOMPARE(idsShown(), byClass);
  }

  // With several tiles selected the merge target (the current one) carries a visible mark.
  void mergeTargetIsMarked() {
    ProjectSession wSession;
    Workbench w(&wSession);
    w.resize(900, 600);
    show(w);
    QVERIFY(openIn(w, freshProject()));
    auto yellowIn = [&](int proxyRow) {
      const QRect r = w.clusterView()->visualRect(w.clusterProxy()->index(proxyRow, 0));
      const QImage img = w.clusterView()->viewport()->grab(r).toImage();
      int n = 0;
      for (int y = 0; y < img.height(); ++y)
        for (int x = 0; x < img.width(); ++x) {
          const QColor c = img.pixelColor(x, y);
          n += c.red() > 240 && c.green() > 180 && c.green() < 220 && c.blue() < 40;
        }
      return n;
    };
    select(w, {0});
    QCOMPARE(yellowIn(0), 0);  // one tile: no merge, no mark
    select(w, {0, 1});
    const int current = w.clusterView()->currentIndex().row();
    QTRY_VERIFY(yellowIn(current) > 500);
    QCOMPARE(yellowIn(current == 0 ? 1 : 0), 0);
    QCOMPARE(w.selectedClusters().at(0), w.clusterProxy()->index(current, 0).data(IdRole).toLongLong());
  }

  void moveSequencesToANewClusterAndJunk() {
    ProjectSession wSession;
    Workbench w(&wSession);
    show(w);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    select(w, {0});
    QVERIFY(w.sequenceModel()->rowCount() >= 2);
    QItemSelection sel;
    sel.select(w.sequenceModel()->index(0), w.sequenceModel()->index(1));
    w.sequenceView()->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
    QVector<qint64> moved = w.selectedSequences();
    QCOMPARE(moved.size(), 2);
    w.sequenceView()->setFocus();
    QTest::keyClick(w.sequenceView(), Qt::Key_N);
    QCOMPARE(w.clusterModel()->rowCount(), 9);
    qint64 newCluster = count(path, "SELECT cluster_id FROM cluster_members WHERE sequence_id = " + std::to_string(moved[0]));
    QCOMPARE(count(path, "SELECT count(*) FROM cluster_members WHERE cluster_id = " + std::to_string(newCluster)), 2);
    // Drop onto a tile: the same service through the model's drop signal.
    int other = w.clusterModel()->rowOf(newCluster) == 0 ? 1 : 0;
    qint64 target = w.clusterModel()->idAt(other);
    QVERIFY(w.moveSequences(moved, target));
    QCOMPARE(w.clusterModel()->rowCount(), 8);  // the emptied new cluster disappears
    QCOMPARE(count(path, "SELECT cluster_id FROM cluster_members WHERE sequence_id = " + std::to_string(moved[1])), target);
    select(w, {0, 1});
    w.clusterView()->setFocus();
    QTest::keyClick(w.clusterView(), Qt::Key_J);
    QCOMPARE(count(path, "SELECT count(*) FROM clusters WHERE junk = 1"), 2);
  }

  void classRenameRecolourDeleteAreUndoable() {
    ProjectSession wSession;
    Workbench w(&wSession);
    QString path = freshProject();
    QVERIFY(openIn(w, path));
    QVERIFY(w.createClass("coral"));
    qint64 id = count(path, "SELECT id FROM classes WHERE name = 'coral'");
    select(w, {0, 1});
    QVERIFY(w.assignSelected(0));
    QVERIFY(w.renameClass(id, "brain coral"));
    QVERIFY(w.recolorClass(id, "#123456"));
    QCOMPARE(count(path, "SELECT count(*) FROM classes WHERE name = 'brain coral' AND color = '#123456'"), 1);
    QCOMPARE(w.clusterProxy()->index(0, 0).data(ClassNameRole).toString(), QString("brain coral"));
    QVERIFY(!w.renameClass(id, ""));  // refused with a message, nothing on the stack
    int steps = w.undoStack()->count();
    QVERIFY(w.deleteClass(id));
    QCOMPARE(count(path, "SELECT count(*) FROM clusters WHERE class_id IS NOT NULL"), 0);
    QCOMPARE(w.undoStack()->count(), steps + 1);
    w.undoStack()->undo();
    QCOMPARE(count(path, "SELECT count(*) FROM clusters WHERE class_id = " + std::to_string(id)), 2);
    w.undoStack()->undo();
    w.undoStack()->undo();
    QCOMPARE(count(path, "SELECT count(*) FROM classes WHERE name = 'coral'"), 1);
  }

  void historySurvivesReopening() {
    QString path = freshProject();
    {
      ProjectSession wSession;
      Workbench w(&wSession);
      QVERIFY(openIn(w, path));
      select(w, {0, 1});
      QVERIFY(w.mergeSelected());
      QVERIFY(w.createClass("rubble"));
      QCOMPARE(w.undoStack()->count(), 2);
    }
    ProjectSession wSession;
    Workbench w(&wSession);
    QVERIFY(openIn(w, path));
    QCOMPARE(w.undoStack()->count(), 2);
    QCOMPARE(w.undoStack()->index(), 2);
    QVERIFY(w.undoStack()->canUndo());
    w.undoStack()->undo();
    w.undoStack()->undo();
    QCOMPARE(count(path, "SELECT count(*) FROM clusters"), 8);
    QCOMPARE(count(path, "SELECT count(*) FROM classes"), 0);
    QCOMPARE(w.clusterModel()->rowCount(), 8);
  }

  void aFailingEditLeavesModelAndDatabaseConsistent() {
    QString path = freshProject();
    ProjectSession wSession;
    Workbench w(&wSession);
    QVERIFY(openIn(w, path));
    QSignalSpy errors(&w, &Workbench::errorOccurred);
    // Another process holds the write lock: the edit fails after the busy timeout.
    Database other(path.toStdString(), OpenMode::ReadWrite, 100);
    other.exec("BEGIN IMMEDIATE");
    select(w, {0, 1});
    w.mergeSelected();
    QCOMPARE(errors.count(), 1);
    QVERIFY(w.lastError().contains("locked"));
    QCOMPARE(w.undoStack()->count(), 0);
    QCOMPARE(w.clusterModel()->rowCount(), 8);
    other.exec("ROLLBACK");
    QCOMPARE(count(path, "SELECT count(*) FROM clusters"), 8);
    QCOMPARE(count(path, "SELECT count(*) FROM journal"), 0);
    // And the next edit works.
    select(w, {0, 1});
    QVERIFY(w.mergeSelected());
    QCOMPARE(w.clusterModel()->rowCount(), 7);
  }

  void thumbnailsLoadOffTheGuiThread() {
    QString path = freshProject();
    ThumbnailLoader loader;
    loader.setProject(path);
    qint64 patch = count(path, "SELECT min(id) FROM patches");
    QSignalSpy loaded(&loader, &ThumbnailLoader::loaded);
    QVERIFY(loader.patch(patch).isNull());  // first ask: queued
    QVERIFY(loaded.wait(5000));
    QImage img = loader.patch(patch);
    QCOMPARE(img.size(), QSize(128, 128));
    QVERIFY(loader.cachedBytes() >= 128 * 128 * 4);
  }

  void workbenchInTheWindowScreenshot() {
    QString path = freshProject();
    MainWindow win;
    win.resize(1280, 800);
    win.show();
    QVERIFY(win.openProject(path));
    QVERIFY(win.workbench()->hasClustering());
    win.workbench()->createClass("branching coral");
    select(*win.workbench(), {0});
    win.workbench()->assignSelected(0);
    select(*win.workbench(), {1});
    // Let the thumbnails arrive.
    QTRY_VERIFY_WITH_TIMEOUT(win.workbench()->thumbnails()->pending() == 0, 10000);
    QTest::qWait(200);
    QDir().mkpath(REEF_SCREENSHOT_DIR);
    QVERIFY(win.grab().save(QString(REEF_SCREENSHOT_DIR) + "/workbench.png"));
  }
};

QTEST_MAIN(WorkbenchTest)
#include "workbench_test.moc"
