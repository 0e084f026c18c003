// QtTest of the search tab: exemplars picked in the workbench (E / Shift+E) and drawn as boxes in the
// preview land in the project in rank order; reordering (drag and drop through the model, Up/Down),
// weights, the negative flag and removal go to the database; the preview computes heatmaps off the
// GUI thread and their peak lies where the exemplar came from; a corrupt image and a truncated video
// show a message instead of a frame. Screenshots of the panel and the preview are saved.

#include <QAction>
#include <QComboBox>
#include <QApplication>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFile>
#include <QItemSelectionModel>
#include <QLabel>
#include <QListView>
#include <QMimeData>
#include <QSettings>
#include <QSignalSpy>
#include <QSortFilterProxyModel>
#include <QStatusBar>
#include <QStandardPaths>
#include <QTabWidget>
#include <QTableView>
#include <QTemporaryDir>
#include <QUndoStack>
#include <QtTest>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <random>

#include "core/project/curation.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/search/overlay.h"
#include "core/project/search_service.h"
#include "core/store/database.h"
#include "core/synth/synth.h"
#include "core/util/job.h"
#include "tests/common/ui_fixture.h"
#include "tests/ui/search_fixture.h"
#include "ui/cluster_models.h"
#include "ui/main_window.h"
#include "ui/project_session.h"
#include "ui/preview_view.h"
#include "ui/message_banner.h"
#include "ui/search_panel.h"
#include "ui/search_tab.h"
#include "ui/workbench.h"

using namespace reef;
using namespace reef::ui;

using test::kRegionA;
using test::kRegionB;
using test::openOnSearch;
using test::writeTestImage;

class SearchTabTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;
  QString m_template;
  QString m_video;
  int m_counter = 0;

  QString freshProject() { return test::copyProject(m_dir.path(), m_template, m_counter); }

  // (patch id, sequence id, negative) of a search's exemplars by rank, read on a connection of its own.
  static QVector<std::tuple<qint64, qint64, bool>> stored(const QString& path, const std::string& search = "default") {
    Database db(path.toStdString(), OpenMode::ReadOnly);
    QVector<std::tuple<qint64, qint64, bool>> out;
    auto& q = db.prepare("SELECT e.patch_id, p.sequence_id, e.negative FROM exemplars e LEFT JOIN patches p ON p.id = e.patch_id "
                         "WHERE e.search = ? ORDER BY e.rank");
    q.bind(1, search);
    while (q.step()) out.push_back({q.isNull(0) ? 0 : q.int64(0), q.isNull(1) ? 0 : q.int64(1), q.int64(2) != 0});
    q.reset();
    return out;
  }
  static QVector<qint64> storedIds(const QString& path) {
    Database db(path.toStdString(), OpenMode::ReadOnly);
    QVector<qint64> out;
    auto& q = db.prepare("SELECT id FROM exemplars WHERE search = 'default' ORDER BY rank");
    while (q.step()) out << q.int64(0);
    q.reset();
    return out;
  }

  static void show(QWidget& w) { test::showActive(w); }

  // Selects sequences (rows of the sequence view) of the first cluster.
  static QVector<qint64> selectSequences(Workbench& wb, const QVector<int>& rows) {
    wb.clusterView()->selectionModel()->setCurrentIndex(wb.clusterProxy()->index(0, 0), QItemSelectionModel::ClearAndSelect);
    QVector<qint64> ids;
    for (int r : rows) ids << wb.sequenceModel()->index(r).data(IdRole).toLongLong();
    test::selectRows(wb.sequenceView(), wb.sequenceModel(), rows);
    return ids;
  }

  // Waits until the preview has shown a result for `frame` computed after `since` results.
  static bool waitResult(PreviewPanel* p, quint64 since, qint64 frame = -1, int timeoutMs = 30000) {
    return test::waitPreviewResult(p, since, frame, timeoutMs);
  }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(m_dir.isValid());
    m_video = test::startUiTestCase(m_dir.path(), 30);
    m_template = m_dir.path() + "/template.reef";
    test::writeClusteredProject(m_template, m_video, 4, 8);
    if (QTest::currentTestFailed()) return;
    writeTestImage(m_dir.path() + "/pasted.png");
  }

  void workbenchKeysAddExemplarsInRankOrder() {
    MainWindow w;
    w.resize(1280, 800);
    show(w);
    QString path = freshProject();
    QVERIFY(w.openProject(path));
    Workbench* wb = w.workbench();
    w.showWorkbench(true);
    QTRY_VERIFY(wb->sequenceModel()->rowCount() >= 3);
    // Two sequences as exemplars by the action, one as a negative by the key.
    QVector<qint64> first = selectSequences(*wb, {0, 1});
    wb->action(QStringLiteral("exemplar"))->trigger();
    QVector<qint64> third = selectSequences(*wb, {2});
    wb->sequenceView()->setFocus();
    QTest::keyClick(wb->sequenceView(), Qt::Key_E, Qt::ShiftModifier);
    auto rows = stored(path);
    QCOMPARE(rows.size(), 3);
    QCOMPARE(std::get<1>(rows[0]), first[0]);
    QCOMPARE(std::get<1>(rows[1]), first[1]);
    QCOMPARE(std::get<1>(rows[2]), third[0]);
    QVERIFY(!std::get<2>(rows[0]) && !std::get<2>(rows[1]) && std::get<2>(rows[2]));
    // The middle patch of each sequence.
    {
      Database db(path.toStdString(), OpenMode::ReadOnly);
      const qint64 expected = db.queryInt("SELECT id FROM patches WHERE sequence_id = ? ORDER BY ord LIMIT 1 OFFSET "
                                          "(SELECT count(*) FROM patches WHERE sequence_id = ?) / 2",
                                          static_cast<std::int64_t>(first[0]), static_cast<std::int64_t>(first[0]));
      QCOMPARE(std::get<0>(rows[0]), expected);
    }
    // The panel shows them, with thumbnails and 1/rank fusion weights among the positives.
    SearchPanel* panel = w.searchTab()->panel();
    QCOMPARE(panel->model()->rowCount(), 3);
    QVERIFY(!panel->model()->index(0, ExemplarModel::RankColumn).data(Qt::DecorationRole).value<QImage>().isNull());
    QCOMPARE(panel->model()->index(0, ExemplarModel::FusionColumn).data().toString(), QStringLiteral("1.000"));
    QCOMPARE(panel->model()->index(1, ExemplarModel::FusionColumn).data().toString(), QStringLiteral("0.500"));
    QCOMPARE(panel->model()->index(2, ExemplarModel::NegativeColumn).data(Qt::CheckStateRole).toInt(), int(Qt::Checked));
    // Every patch of a sequence: consecutive ranks.
    selectSequences(*wb, {3});
    Database db(path.toStdString(), OpenMode::ReadOnly);
    const qint64 length = db.queryInt("SELECT count(*) FROM patches WHERE sequence_id = ?",
                                      static_cast<std::int64_t>(wb->selectedSequences()[0]));
    wb->action(QStringLiteral("exemplar_all"))->trigger();
    QCOMPARE(qint64(stored(path).size()), 3 + length);
    // Nothing selected: refused, nothing added.
    wb->sequenceView()->selectionModel()->clearSelection();
    QVERIFY(!wb->useSelectionAsExemplar(false));
    QCOMPARE(qint64(stored(path).size()), 3 + length);
    // One chosen patch (the context menu's "Use one patch as exemplar" emits this).
    const qint64 lastPatch = db.queryInt("SELECT id FROM patches WHERE sequence_id = ? ORDER BY ord DESC LIMIT 1",
                                         static_cast<std::int64_t>(first[1]));
    Q_EMIT wb->patchExemplarRequested(lastPatch, true);
    QCOMPARE(qint64(stored(path).size()), 4 + length);
    QCOMPARE(std::get<0>(stored(path).back()), lastPatch);
    QVERIFY(std::get<2>(stored(path).back()));
    // The exemplars went through the workbench's own connection: its next edit is not refused as a
    // change "by another program".
    const int clusters = wb->clusterModel()->rowCount();
    wb->selectClusters({wb->clusterModel()->idAt(0), wb->clusterModel()->idAt(1)});
    QVERIFY2(wb->mergeSelected(), qPrintable(wb->lastError()));
    QCOMPARE(wb->clusterModel()->rowCount(), clusters - 1);
    QCOMPARE(w.searchTab()->project(), wb->project());
  }

  void panelReordersWeightsNegatesAndRemoves() {
    QString path = freshProject();
    {
      auto p = Project::open(path.toStdString());
      std::vector<std::int64_t> seqs;
      auto& q = p->db().prepare("SELECT id FROM sequences ORDER BY id LIMIT 4");
      while (q.step()) seqs.push_back(q.int64(0));
      q.reset();
      for (auto s : seqs) addSequenceExemplars(*p, "default", s);
    }
    ProjectSession session;
    SearchTab tab(&session);
    QVERIFY(session.open(path));
    SearchPanel* panel = tab.panel();
    ExemplarModel* m = panel->model();
    QCOMPARE(m->rowCount(), 4);
    const QVector<qint64> ids = storedIds(path);
    QSignalSpy changed(panel, &SearchPanel::exemplarsChanged);
    // Drag the last row before the first (what the view's drop does).
    std::unique_ptr<QMimeData> mime(m->mimeData({m->index(3, 0)}));
    QVERIFY(m->canDropMimeData(mime.get(), Qt::MoveAction, 0, 0, QModelIndex()));
    QVERIFY(m->dropMimeData(mime.get(), Qt::MoveAction, 0, 0, QModelIndex()));
    QTRY_COMPARE(storedIds(path), (QVector<qint64>{ids[3], ids[0], ids[1], ids[2]}));
    QCOMPARE(m->idAt(0), ids[3]);
    QCOMPARE(m->index(0, 0).data().toString(), QStringLiteral("#1"));
    // Dropping two rows onto row 3 (before it).
    mime.reset(m->mimeData({m->index(0, 0), m->index(1, 0)}));
    QVERIFY(m->dropMimeData(mime.get(), Qt::MoveAction, -1, -1, m->index(3, 0)));
    QTRY_COMPARE(storedIds(path), (QVector<qint64>{ids[1], ids[3], ids[0], ids[2]}));
    // Up / Down by rows.
    QVERIFY(panel->moveRow(3, 0));
    QCOMPARE(storedIds(path), (QVector<qint64>{ids[2], ids[1], ids[3], ids[0]}));
    QVERIFY(!panel->moveRow(0, -1));
    // Weight and negative through the model (the table's editors).
    QVERIFY(panel->setWeight(1, 2.5));
    QVERIFY(panel->setNegative(2, true));
    {
      Database db(path.toStdString(), OpenMode::ReadOnly);
      QCOMPARE(db.queryInt("SELECT CAST(weight * 100 AS INTEGER) FROM exemplars WHERE id = ?", static_cast<std::int64_t>(ids[1])), 250);
      QCOMPARE(db.queryInt("SELECT negative FROM exemplars WHERE id = ?", static_cast<std::int64_t>(ids[3])), 1);
    }
    // Fusion weights follow: positives ranks 1, 2, 3 (ids 2, 1, 0) -> 1, 0.5 x 2.5, 1/3; the negative 1.
    QCOMPARE(m->index(1, ExemplarModel::FusionColumn).data().toString(), QStringLiteral("1.250"));
    QCOMPARE(m->index(3, ExemplarModel::FusionColumn).data().toString(), QStringLiteral("0.333"));
    QCOMPARE(m->index(2, ExemplarModel::FusionColumn).data().toString(), QStringLiteral("1.000"));
    // Editing a weight in the table's spin box writes it.
    tab.show();
    QTableView* table = panel->table();
    const QModelIndex wi = m->index(0, ExemplarModel::WeightColumn);
    table->setCurrentIndex(wi);
    table->edit(wi);
    auto* spin = table->findChild<QDoubleSpinBox*>();
    QVERIFY(spin);
    spin->setValue(3.0);
    QTest::keyClick(spin, Qt::Key_Return);
    QTRY_COMPARE(m->index(0, ExemplarModel::WeightColumn).data(Qt::EditRole).toDouble(), 3.0);
    {
      Database db(path.toStdString(), OpenMode::ReadOnly);
      QCOMPARE(db.queryInt("SELECT CAST(weight AS INTEGER) FROM exemplars WHERE id = ?", static_cast<std::int64_t>(ids[2])), 3);
    }
    QVERIFY(panel->setWeight(0, 1.0));
    // A weight of 0 is refused with a message; nothing changes.
    QVERIFY(!panel->setWeight(0, 0.0));
    QVERIFY(panel->lastError().contains(QStringLiteral("weight")));
    // The rank rule changes the fusion weights and is stored.
    QVERIFY(panel->setRankRule(QStringLiteral("equal")));
    QCOMPARE(m->index(3, ExemplarModel::FusionColumn).data().toString(), QStringLiteral("1.000"));
    {
      auto p = Project::open(path.toStdString(), OpenMode::ReadOnly);
      QCOMPARE(searchSettings(*p, "default").rankRule, std::string("equal"));
    }
    // Remove closes the ranks.
    QVERIFY(panel->removeRow(0));
    QCOMPARE(storedIds(path), (QVector<qint64>{ids[1], ids[3], ids[0]}));
    QCOMPARE(m->index(2, 0).data().toString(), QStringLiteral("#3"));
    QVERIFY(changed.count() >= 6);
    // A second search keeps its own list.
    QVERIFY(panel->setSearch(QStringLiteral("brain coral")));
    QCOMPARE(m->rowCount(), 0);
    QVERIFY(panel->setSearch(QStringLiteral("default")));
    QCOMPARE(m->rowCount(), 3);
  }

  // Every exemplar edit is one undo step (SearchPanel::undoStack, core snapshotSearch /
  // restoreSearch): the project goes back to exactly what it held, crops and ids included, and redo
  // forward again; successive settings edits merge into one step; Ctrl+Z in the tab undoes.
  void exemplarEditsAreUndoable() {
    QString path = freshProject();
    std::vector<std::int64_t> seqs;
    {
      auto p = Project::open(path.toStdString());
      auto& q = p->db().prepare("SELECT id FROM sequences ORDER BY id LIMIT 3");
      while (q.step()) seqs.push_back(q.int64(0));
      q.reset();
    }
    ProjectSession session;
    SearchTab tab(&session);
    QVERIFY(session.open(path));
    SearchPanel* panel = tab.panel();
    QUndoStack* undo = panel->undoStack();
    auto state = [&] {
      Database db(path.toStdString(), OpenMode::ReadOnly);
      std::string out;
      auto& q = db.prepare("SELECT id, rank, weight, negative, coalesce(patch_id, 0), length(coalesce(image, '')) FROM exemplars "
                           "WHERE search = 'default' ORDER BY id");
      while (q.step())
        out += std::to_string(q.int64(0)) + ":" + std::to_string(q.int64(1)) + ":" + std::to_string(q.real(2)) + ":" +
               std::to_string(q.int64(3)) + ":" + std::to_string(q.int64(4)) + ":" + std::to_string(q.int64(5)) + ";";
      q.reset();
      auto& r = db.prepare("SELECT coalesce((SELECT rank_rule || '/' || negative_gain FROM searches WHERE name = 'default'), '-')");
      r.step();
      out += r.text(0);
      r.reset();
      return out;
    };
    const std::string empty = state();
    QVERIFY(panel->addSequences({seqs[0], seqs[1], seqs[2]}, false));
    const std::string added = state();
    QVERIFY(added != empty);
    QCOMPARE(undo->count(), 1);  // the three adds are one step
    QVERIFY(panel->setWeight(1, 2.5));
    const std::string weighted = state();
    QVERIFY(panel->moveRow(2, 0));
    const std::string moved = state();
    QVERIFY(panel->removeRow(0));
    const std::string removed = state();
    QCOMPARE(panel->model()->rowCount(), 2);
    QCOMPARE(undo->count(), 4);
    QCOMPARE(undo->undoText(), QStringLiteral("Remove an exemplar"));
    // Undo walks back through every state, the removed exemplar coming back with its id and rank.
    undo->undo();
    QCOMPARE(state(), moved);
    QCOMPARE(panel->model()->rowCount(), 3);
    undo->undo();
    QCOMPARE(state(), weighted);
    undo->undo();
    QCOMPARE(state(), added);
    undo->undo();
    QCOMPARE(state(), empty);
    QCOMPARE(panel->model()->rowCount(), 0);
    QVERIFY(!undo->canUndo());
    // Redo forward again.
    undo->redo();
    undo->redo();
    QCOMPARE(state(), weighted);
    // A new edit after undos drops the redo path.
    QVERIFY(panel->setNegative(0, true));
    QVERIFY(!undo->canRedo());
    // Settings edits in a row (a spin box stepping) are one step.
    const std::string beforeSettings = state();
    const int steps = undo->count();
    QVERIFY(panel->setNegativeGain(1.5));
    QVERIFY(panel->setNegativeGain(2.0));
    QVERIFY(panel->setRankRule(QStringLiteral("equal")));
    QCOMPARE(undo->count(), steps + 1);
    QVERIFY(state() != beforeSettings);
    // Ctrl+Z in the tab undoes it.
    tab.show();
    QVERIFY(QTest::qWaitForWindowExposed(&tab));
    panel->table()->setFocus();
    QTest::keyClick(panel->table(), Qt::Key_Z, Qt::ControlModifier);
    QTRY_COMPARE(state(), beforeSettings);
    // An undo the project no longer allows (the exemplar's patch deleted elsewhere) is refused with
    // a message, changes nothing, and clears the history.
    {
      auto p = Project::open(path.toStdString());
      p->db().exec("PRAGMA foreign_keys = ON");
      const std::int64_t patch = p->db().queryInt("SELECT patch_id FROM exemplars WHERE search = 'default' ORDER BY rank LIMIT 1");
      p->db().exec("DELETE FROM patches WHERE id = " + std::to_string(patch));
    }
    panel->reload();
    const std::string afterDelete = state();
    undo->undo();  // the negative flag, on an exemplar whose patch is gone
    QCOMPARE(state(), afterDelete);
    QVERIFY(panel->lastError().contains(QStringLiteral("refused")));
    QTRY_COMPARE(undo->count(), 0);
  }

  void previewPeakFollowsTheDrawnExemplars() {
    QString path = freshProject();
    MainWindow w;
    QVERIFY(openOnSearch(w, path));
    PreviewPanel* preview = w.searchTab()->preview();
    SearchPanel* panel = w.searchTab()->panel();
    // A still image with two pasted textures; no exemplar yet: a frame and a message, no heatmap.
    const QString image = m_dir.path() + "/pasted.png";
    quint64 n = preview->resultsReceived();
    preview->openFile(image);
    QVERIFY(waitResult(preview, n, 0));
    QVERIFY(!preview->view()->frame().isNull());
    QVERIFY(preview->lastResult().map.empty());
    QVERIFY(preview->statusText().contains(QStringLiteral("no exemplars")));
    // Draw a box on region A with the mouse: the selection is in frame pixels.
    PreviewView* view = preview->view();
    const QRectF fr = view->frameRect();
    const double scale = fr.width() / 640.0;
    auto toWidget = [&](QPoint p) { return QPointF(fr.left() + (p.x() + 0.5) * scale, fr.top() + (p.y() + 0.5) * scale).toPoint(); };
    auto send = [&](QEvent::Type type, QPoint at, Qt::MouseButtons buttons) {
      QMouseEvent e(type, at, view->mapToGlobal(at), Qt::LeftButton, buttons, Qt::NoModifier);
      QApplication::sendEvent(view, &e);
    };
    QSignalSpy selected(view, &PreviewView::selectionChanged);
    send(QEvent::MouseButtonPress, toWidget(kRegionA.topLeft()), Qt::LeftButton);
    send(QEvent::MouseMove, toWidget(kRegionA.center()), Qt::LeftButton);
    send(QEvent::MouseButtonRelease, toWidget(kRegionA.bottomRight()), Qt::NoButton);
    QCOMPARE(selected.count(), 1);
    const QRect drawn = view->selection();
    QVERIFY2(std::abs(drawn.left() - kRegionA.left()) <= 2 && std::abs(drawn.top() - kRegionA.top()) <= 2 &&
                 std::abs(drawn.right() - kRegionA.right()) <= 3 && std::abs(drawn.bottom() - kRegionA.bottom()) <= 3,
             qPrintable(QStringLiteral("drawn %1,%2 %3x%4").arg(drawn.x()).arg(drawn.y()).arg(drawn.width()).arg(drawn.height())));
    // Add exactly region A (the E key's path).
    n = preview->resultsReceived();
    preview->view()->setSelection(kRegionA);
    QVERIFY(preview->requestBoxExemplar(false));
    QCOMPARE(panel->model()->rowCount(), 1);
    QVERIFY(waitResult(preview, n, 0));
    const HeatmapFrame& r = preview->lastResult();
    QVERIFY2(!r.map.empty(), qPrintable(r.searchMessage));
    QCOMPARE(r.map.cols, 640);
    QCOMPARE(r.map.rows, 480);
    QVERIFY2(kRegionA.contains(r.peak), qPrintable(QStringLiteral("peak at %1,%2").arg(r.peak.x()).arg(r.peak.y())));
    QVERIFY(!r.colours.isNull());
    QVERIFY(!preview->fpsText().isEmpty());
    QVERIFY(preview->fpsText().contains(QStringLiteral("ms per frame")));
    // Region A is on the left: the steering regions say so.
    QCOMPARE(r.sums.best(), Roll::Left);
    // The stored exemplar is the box on the file.
    {
      auto p = Project::open(path.toStdString(), OpenMode::ReadOnly);
      auto ex = listExemplars(*p, "default");
      QCOMPARE(int(ex.size()), 1);
      QCOMPARE(ex[0].origin, ExemplarOrigin::File);
      QCOMPARE(ex[0].box.x, kRegionA.x());
      QCOMPARE(ex[0].box.width, kRegionA.width());
    }
    // A turns negative, B positive: the peak moves to B, computed from the cached descriptor.
    n = preview->resultsReceived();
    preview->view()->setSelection(kRegionB);
    QVERIFY(preview->requestBoxExemplar(false));
    QVERIFY(panel->setNegative(0, true));
    QVERIFY(waitResult(preview, n, 0));
    const HeatmapFrame& r2 = preview->lastResult();
    QVERIFY2(!r2.map.empty(), qPrintable(r2.searchMessage));
    QCOMPARE(r2.exemplars, 2);
    QVERIFY(r2.descriptorCached);
    QVERIFY2(kRegionB.contains(r2.peak), qPrintable(QStringLiteral("peak at %1,%2").arg(r2.peak.x()).arg(r2.peak.y())));
    QCOMPARE(r2.sums.best(), Roll::Right);
    // Region A is now below the background: the negative was subtracted.
    const float atA = r2.map.at<float>(kRegionA.center().y(), kRegionA.center().x());
    const float atB = r2.map.at<float>(kRegionB.center().y(), kRegionB.center().x());
    qInfo("fused map with A negative and B positive: %.3f at A's centre, %.3f at B's centre", atA, atB);
    QVERIFY(atA < 0.0f);
    QVERIFY(atB > 0.3f);
    // Fitted (the default): the scale is the map's own 2nd-98th percentile, so its best place has the
    // last colour and its worst the first.
    QVERIFY(preview->colourFit());
    QVERIFY(r2.fitted);
    const auto [fitLo, fitHi] = robustRange(r2.map);
    QCOMPARE(r2.lo, fitLo);
    QCOMPARE(r2.hi, fitHi);
    {
      OverlayOptions o;
      o.lo = fitLo;
      o.hi = fitHi;
      const cv::Mat c = colorizeHeatmap(r2.map, o);
      const cv::Vec3b px = c.at<cv::Vec3b>(r2.peak.y(), r2.peak.x());
      QCOMPARE(r2.colours.pixel(r2.peak), qRgb(px[2], px[1], px[0]));
    }
    // The colour scale from just above B's value: B's centre now has the first colour, like A's.
    const QPoint a = kRegionA.center(), b = kRegionB.center();
    const QImage before = r2.colours;
    QVERIFY(before.pixel(b) != before.pixel(a));
    n = preview->resultsReceived();
    const double lo = std::max(0.5, double(atB) + 0.01);
    preview->setColourRange(lo, lo + 0.5);
    QVERIFY(waitResult(preview, n, 0));
    QCOMPARE(preview->lastResult().colours.pixel(b), preview->lastResult().colours.pixel(a));
    QVERIFY(!preview->colourFit());  // a fixed range stops the fitting
    QVERIFY(!preview->lastResult().fitted);
    preview->setColourRange(0.0, 1.0);
    // Only negatives: a message, no heatmap, no crash.
    n = preview->resultsReceived();
    QVERIFY(panel->setNegative(1, true));
    QVERIFY(waitResult(preview, n, 0));
    QVERIFY(preview->lastResult().map.empty());
    QVERIFY(preview->statusText().contains(QStringLiteral("only negative")));
    QVERIFY(panel->setNegative(1, false));
    QVERIFY(waitResult(preview, n + 1, 0));
    QVERIFY(!preview->lastResult().map.empty());
  }

  void previewPlaysASourceAndReportsFps() {
    QString path = freshProject();
    {
      auto p = Project::open(path.toStdString());
      // Two tracked sequences (the second at half weight) and a random patch as "not this".
      std::int64_t seq = p->db().queryInt("SELECT id FROM sequences ORDER BY length DESC, id LIMIT 1");
      addSequenceExemplars(*p, "default", seq);
      ExemplarAdd half;
      half.weight = 0.5;
      addSequenceExemplars(*p, "default", p->db().queryInt("SELECT id FROM sequences ORDER BY length DESC, id LIMIT 1 OFFSET 1"), false, half);
      ExemplarAdd negative;
      negative.negative = true;
      const std::int64_t random = p->db().queryInt("SELECT id FROM sequences WHERE kind = 'random' ORDER BY id LIMIT 1");
      QVERIFY(random != 0);
      addSequenceExemplars(*p, "default", random, false, negative);
    }
    MainWindow w;
    QVERIFY(openOnSearch(w, path));
    PreviewPanel* preview = w.searchTab()->preview();
    // The project's source opens on frame 0.
    QVERIFY(waitResult(preview, 0, 0));
    QCOMPARE(preview->source().sourceId, qint64(1));
    QVERIFY(!preview->lastResult().map.empty());
    QCOMPARE(preview->lastResult().map.cols, 320);
    // The patch exemplar's box is drawn on its own frame.
    Exemplar e;
    {
      auto p = Project::open(path.toStdString(), OpenMode::ReadOnly);
      e = listExemplars(*p, "default").front();
    }
    quint64 n = preview->resultsReceived();
    preview->showFrame(e.frameIndex);
    QVERIFY(waitResult(preview, n, e.frameIndex));
    // Play to the end: frames advance at the source rate, the worker drops what it cannot do.
    n = preview->resultsReceived();
    preview->showFrame(0);
    QVERIFY(waitResult(preview, n, 0));
    n = preview->resultsReceived();
    preview->setPlaying(true);
    QVERIFY(preview->isPlaying());
    QTRY_VERIFY_WITH_TIMEOUT(!preview->isPlaying(), 20000);
    QVERIFY(preview->resultsReceived() >= n + 3);
    QCOMPARE(preview->currentFrame(), qint64(29));
    const double fps = preview->achievedFps();
    QVERIFY(fps > 0);
    qInfo("preview on %dx%d frames, classic backend, 3 exemplars: %.1f heatmaps per second while playing (%s), "
          "%llu requests dropped; last: %s",
          preview->lastResult().frame.width(), preview->lastResult().frame.height(), fps, qPrintable(preview->fpsText()),
          static_cast<unsigned long long>(preview->worker()->dropped()),
          qPrintable(preview->findChild<QLabel*>(QStringLiteral("previewTimings"))->text()));
    // The screenshots: the search tab on the reef with its exemplar, and the panel alone.
    n = preview->resultsReceived();
    preview->showFrame(e.frameIndex);
    QVERIFY(waitResult(preview, n, e.frameIndex));
    QDir().mkpath(REEF_SCREENSHOT_DIR);
    QVERIFY(w.grab().save(QString(REEF_SCREENSHOT_DIR) + "/preview.png"));
    QVERIFY(w.searchTab()->panel()->grab().save(QString(REEF_SCREENSHOT_DIR) + "/search_panel.png"));
    // A box on a frame of the project's source: stored with the source, frame and box; drawn there.
    n = preview->resultsReceived();
    preview->view()->setSelection(QRect(10, 20, 100, 60));
    QVERIFY(preview->requestBoxExemplar(true));
    QVERIFY(!preview->requestBoxExemplar(true));  // the box is used up
    QVERIFY(waitResult(preview, n, e.frameIndex));
    {
      auto p = Project::open(path.toStdString(), OpenMode::ReadOnly);
      auto ex = listExemplars(*p, "default");
      QCOMPARE(int(ex.size()), 4);
      QCOMPARE(ex[3].origin, ExemplarOrigin::SourceFrame);
      QCOMPARE(ex[3].sourceId, std::int64_t(1));
      QCOMPARE(ex[3].frameIndex, std::int64_t(e.frameIndex));
      QCOMPARE(ex[3].box, cv::Rect(10, 20, 100, 60));
      QVERIFY(ex[3].negative);
    }
    QCOMPARE(preview->lastResult().exemplars, 4);
    // A box smaller than one descriptor cell is refused with the reason; nothing is added.
    preview->view()->setSelection(QRect(10, 20, 20, 60));
    QVERIFY(preview->requestBoxExemplar(false));
    QVERIFY2(w.searchTab()->panel()->lastError().contains(QStringLiteral("smaller than one descriptor cell")),
             qPrintable(w.searchTab()->panel()->lastError()));
    QCOMPARE(w.searchTab()->panel()->model()->rowCount(), 4);
    // E right after a box, with the focus left in the scale's spin box: the click on the frame takes
    // the focus, so the key adds the box (it once did nothing).
    {
      auto* spin = preview->findChildren<QDoubleSpinBox*>().value(0);
      QVERIFY(spin);
      w.activateWindow();
      spin->setFocus();
      QTest::mouseClick(preview->view(), Qt::LeftButton, Qt::NoModifier, preview->view()->rect().center());
      QCOMPARE(QApplication::focusWidget(), static_cast<QWidget*>(preview->view()));
      preview->view()->setSelection(QRect(40, 40, 96, 96));
      QTest::keyClick(QApplication::focusWidget(), Qt::Key_E);
      QTRY_COMPARE(w.searchTab()->panel()->model()->rowCount(), 5);
    }
  }

  // E with no box drawn says so in the tab's banner, above the panels, where the person looks.
  void messagesShowInTheTabBanner() {
    ProjectSession session;
    SearchTab tab(&session);
    tab.resize(1000, 700);
    tab.show();
    QVERIFY(!tab.messageBanner()->isFresh());
    QVERIFY(!tab.preview()->requestBoxExemplar(false));
    QVERIFY(tab.messageBanner()->isVisible() && tab.messageBanner()->isFresh());
    QVERIFY2(tab.messageBanner()->text().contains(QStringLiteral("Draw a box")), qPrintable(tab.messageBanner()->text()));
    QVERIFY(tab.messageBanner()->mapTo(&tab, QPoint(0, 0)).y() < tab.preview()->mapTo(&tab, QPoint(0, 0)).y());
    // In a tall window the banner keeps to its line or two and the panels get the room (it took a
    // fifth of a maximised window, empty but for one line).
    tab.resize(1600, 1000);
    QTest::qWait(50);
    QVERIFY2(tab.messageBanner()->height() <= 3 * tab.messageBanner()->fontMetrics().height() + 20,
             qPrintable(QString::number(tab.messageBanner()->height())));
    QVERIFY(tab.preview()->height() > 800);
  }

  // E and K reach the preview's actions from inside the colour scale's spin boxes too (a number
  // field took the letters as text and dropped them, so nothing happened).
  void previewKeysWorkFromTheScaleBoxes() {
    PreviewPanel preview;
    preview.resize(800, 600);
    preview.show();
    QVERIFY(QTest::qWaitForWindowExposed(&preview));
    preview.activateWindow();
    preview.scaleLowBox()->setFocus();
    QTRY_VERIFY(preview.scaleLowBox()->hasFocus());
    QSignalSpy messages(&preview, &PreviewPanel::statusMessage);
    QTest::keyClick(QApplication::focusWidget(), Qt::Key_E);
    QVERIFY(!messages.isEmpty());
    QVERIFY2(messages.last().at(0).toString().contains(QStringLiteral("Draw a box")), qPrintable(messages.last().at(0).toString()));
    const quint64 n = preview.resultsReceived();
    preview.openFile(m_video, 0);
    QVERIFY(waitResult(&preview, n, 0));
    preview.scaleLowBox()->setFocus();
    QTRY_VERIFY(preview.scaleLowBox()->hasFocus());
    QVERIFY(!preview.isPlaying());
    QTest::keyClick(QApplication::focusWidget(), Qt::Key_K);
    QVERIFY(preview.isPlaying());
    QTest::keyClick(QApplication::focusWidget(), Qt::Key_K);
    QVERIFY(!preview.isPlaying());
    const double before = preview.scaleLowBox()->value();
    QTest::keyClick(QApplication::focusWidget(), Qt::Key_Up);  // the box still takes its own keys
    QVERIFY(preview.scaleLowBox()->value() != before || preview.scaleLowBox()->value() == preview.scaleLowBox()->maximum());
  }

  // A fixed colour range and the "fit to frame" choice come back in a new panel (QSettings).
  void colourScaleIsRemembered() {
    {
      PreviewPanel preview;
      preview.setColourRange(0.62, 0.91);
      QVERIFY(!preview.colourFit());
    }
    {
      PreviewPanel again;
      QVERIFY(!again.colourFit());
      QCOMPARE(again.scaleLowBox()->value(), 0.62);
      again.setColourFit(true);
    }
    PreviewPanel third;
    QVERIFY(third.colourFit());
  }

  void badFilesShowAMessage() {
    PreviewPanel preview;
    preview.resize(800, 600);
    preview.show();
    // A corrupt image.
    const QString bad = m_dir.path() + "/bad.png";
    {
      QFile f(bad);
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write("\x89PNG\r\n\x1a\n this is not really a png");
    }
    quint64 n = preview.resultsReceived();
    preview.openFile(bad);
    QVERIFY(waitResult(&preview, n));
    QVERIFY(preview.view()->frame().isNull());
    QVERIFY2(preview.statusText().contains(QStringLiteral("bad.png")), qPrintable(preview.statusText()));
    QVERIFY(preview.statusText().contains(QStringLiteral("decode")));
    // A video cut in half: its header promises 30 frames; asking past the end says where it ended.
    const QString half = m_dir.path() + "/half.avi";
    {
      QFile in(m_video);
      QVERIFY(in.open(QIODevice::ReadOnly));
      QByteArray bytes = in.readAll();
      QFile out(half);
      QVERIFY(out.open(QIODevice::WriteOnly));
      out.write(bytes.left(bytes.size() / 2));
    }
    n = preview.resultsReceived();
    preview.openFile(half, 0);
    QVERIFY(waitResult(&preview, n, 0));
    QVERIFY(!preview.view()->frame().isNull());
    QCOMPARE(preview.source().frameCount, qint64(30));
    n = preview.resultsReceived();
    preview.showFrame(28);
    QVERIFY(waitResult(&preview, n, 28));
    QVERIFY(preview.view()->frame().isNull());
    QVERIFY2(preview.statusText().contains(QStringLiteral("ends after")), qPrintable(preview.statusText()));
    QVERIFY(preview.source().frameCount < 30);  // the slider now ends where the video does
    // A file that does not exist.
    n = preview.resultsReceived();
    preview.openFile(m_dir.path() + "/missing.mp4");
    QVERIFY(waitResult(&preview, n));
    QVERIFY(preview.statusText().contains(QStringLiteral("missing.mp4")));
  }

  void imageFolderSourceScrubs() {
    // A project source that is a folder of stills: frames are its images in natural order.
    const QString folder = m_dir.path() + "/stills";
    QDir().mkpath(folder);
    for (int i : {1, 2, 10}) {
      cv::Mat img(96 + 32 * (i % 3), 128, CV_8UC3, cv::Scalar(10 * i, 100, 200));
      QVERIFY(cv::imwrite(QStringLiteral("%1/img%2.png").arg(folder).arg(i).toStdString(), img));
    }
    QString path = freshProject();
    {
      auto p = Project::open(path.toStdString());
      auto& q = p->db().prepare("INSERT INTO sources(path, kind, width, height, fps, frame_count) VALUES (?, 'image_folder', 128, 96, 10, 3)");
      q.bind(1, folder.toStdString());
      q.run();
    }
    ProjectSession session;
    SearchTab tab(&session);
    QVERIFY(session.open(path));
    PreviewPanel* preview = tab.preview();
    const qint64 id = [&] {
      Database db(path.toStdString(), OpenMode::ReadOnly);
      return db.queryInt("SELECT id FROM sources WHERE kind = 'image_folder'");
    }();
    quint64 n = preview->resultsReceived();
    QVERIFY(preview->openSource(id, 2));
    QVERIFY(waitResult(preview, n, 2));
    // img10 is the third in natural order: 96 + 32 * (10 % 3) = 128 rows.
    QCOMPARE(preview->view()->frame().height(), 128);
    n = preview->resultsReceived();
    preview->showFrame(1);
    QVERIFY(waitResult(preview, n, 1));
    QCOMPARE(preview->view()->frame().height(), 96 + 64);
    // Past the end is clamped to the last frame.
    n = preview->resultsReceived();
    preview->showFrame(7);
    QVERIFY(waitResult(preview, n, 2));
  }

  void latestFrameWins() {
    // Many requests while the worker is busy: only the last is answered for sure, the rest drop.
    PreviewPanel preview;
    quint64 n = preview.resultsReceived();
    preview.openFile(m_video);
    for (int i = 0; i < 30; ++i) preview.showFrame(i);
    QVERIFY(waitResult(&preview, n, 29));
    QVERIFY(preview.worker()->dropped() > 0);
    QVERIFY(preview.resultsReceived() - n < 31);
    QCOMPARE(preview.lastResult().frameIndex, qint64(29));
  }
};

QTEST_MAIN(SearchTabTest)
#include "search_tab_test.moc"
