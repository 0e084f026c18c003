// The project session (ui/project_session.h): one read-write connection for the whole window, an
// open that fails leaves the open project alone, closing clears the document's undo stacks and
// records the time spent, and another connection's commit is seen (the workbench, the search tab
// and the overview follow it) while the window's own commits are not.

#include <QFile>
#include <QFileInfo>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QUndoStack>
#include <QtTest>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/project/project.h"
#include "core/project/queries.h"
#include "core/project/search_service.h"
#include "core/store/database.h"
#include "tests/common/ui_fixture.h"
#include "ui/cluster_models.h"
#include "ui/main_window.h"
#include "ui/preview_view.h"
#include "ui/project_session.h"
#include "ui/search_panel.h"
#include "ui/search_tab.h"
#include "ui/workbench.h"

using namespace reef;
using namespace reef::ui;

class ProjectSessionTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;
  QString m_template;
  int m_counter = 0;
  QString freshProject() { return test::copyProject(m_dir.path(), m_template, m_counter); }

  static std::vector<std::int64_t> sequences(const QString& path, int n) {
    auto p = Project::open(path.toStdString());
    std::vector<std::int64_t> ids;
    auto& q = p->db().prepare("SELECT id FROM sequences ORDER BY id LIMIT ?");
    q.bind(1, n);
    while (q.step()) ids.push_back(q.int64(0));
    q.reset();
    return ids;
  }

  static void selectClusters(Workbench& w, int a, int b) {
    w.selectClusters({w.clusterModel()->clusterAt(a).id, w.clusterModel()->clusterAt(b).id});
  }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(m_dir.isValid());
    const QString video = test::startUiTestCase(m_dir.path(), 40);
    m_template = m_dir.path() + "/template.reef";
    test::writeClusteredProject(m_template, video, 8, 8);
  }

  // The overview, the workbench and the search tab use the session's one connection: an exemplar
  // added in the search tab is no "change by another program" to the workbench, whose next edit
  // applies.
  void theWindowSharesOneConnection() {
    const QString path = freshProject();
    MainWindow w;
    QVERIFY(w.openProject(path));
    Project* p = w.session()->project();
    QVERIFY(p != nullptr);
    auto* bench = w.findChild<Workbench*>();
    auto* tab = w.findChild<SearchTab*>();
    QVERIFY(bench && tab);
    QCOMPARE(bench->project(), p);
    QCOMPARE(tab->project(), p);
    QCOMPARE(bench->undoStack(), w.session()->curationUndo());
    QCOMPARE(tab->panel()->undoStack(), w.session()->exemplarUndo());
    const auto seqs = sequences(path, 2);
    QVERIFY2(tab->panel()->addSequences({seqs[0]}, false), qPrintable(tab->panel()->lastError()));
    QVERIFY(!w.session()->changedElsewhere());
    selectClusters(*bench, 0, 1);
    QVERIFY2(bench->mergeSelected(), qPrintable(bench->lastError()));
    QCOMPARE(bench->clusterModel()->rowCount(), 7);
  }

  // A file that cannot be opened (a project from a newer version, not a project at all, missing)
  // is refused with the reason, and the project open before stays open and usable.
  void aFailedOpenLeavesTheOpenProjectOpen() {
    const QString path = freshProject();
    const QString newer = freshProject();
    {
      Database db(newer.toStdString(), OpenMode::ReadWrite);
      db.exec("PRAGMA user_version = 999");
    }
    const QString garbage = m_dir.path() + "/garbage.reef";
    {
      QFile f(garbage);
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write(QByteArray(4096, 'x'));
    }
    ProjectSession s;
    Workbench bench(&s);
    QSignalSpy closed(&s, &ProjectSession::closed);
    QVERIFY(s.open(path));
    QVERIFY(bench.hasClustering());
    QVERIFY(!s.open(newer));
    QVERIFY2(s.lastError().contains("newer"), qPrintable(s.lastError()));
    QVERIFY(!s.open(garbage));
    QVERIFY(!s.lastError().isEmpty());
    QVERIFY(!s.open(m_dir.path() + "/missing.reef"));
    QVERIFY(!QFileInfo::exists(m_dir.path() + "/missing.reef"));  // nothing created
    QCOMPARE(closed.count(), 0);
    QCOMPARE(s.path(), QFileInfo(path).absoluteFilePath());
    QVERIFY(bench.hasClustering());
    selectClusters(bench, 0, 1);
    QVERIFY2(bench.mergeSelected(), qPrintable(bench.lastError()));
    // The newer project was not touched.
    Database db(newer.toStdString(), OpenMode::ReadOnly);
    QCOMPARE(db.queryInt("PRAGMA user_version"), 999);
  }

  // Closing clears the document's undo stacks (a history belongs to one project) and records the
  // time spent; reopening rebuilds the curation history from the journal, and the time adds up.
  void closingClearsTheHistoryAndRecordsTheTime() {
    const QString path = freshProject();
    ProjectSession s;
    Workbench bench(&s);
    SearchTab tab(&s);
    QVERIFY(s.open(path));
    selectClusters(bench, 0, 1);
    QVERIFY(bench.mergeSelected());
    QVERIFY(tab.panel()->addSequences({sequences(path, 1)[0]}, false));
    QCOMPARE(s.curationUndo()->count(), 1);
    QCOMPARE(s.exemplarUndo()->count(), 1);
    QTest::qWait(1100);
    QVERIFY(s.secondsSpent() >= 1);
    s.close();
    QVERIFY(!s.isOpen() && s.project() == nullptr && s.path().isEmpty());
    QCOMPARE(s.curationUndo()->count(), 0);
    QCOMPARE(s.exemplarUndo()->count(), 0);
    QVERIFY(!bench.hasClustering());
    QVERIFY(tab.project() == nullptr);
    std::int64_t stored = 0;
    {
      auto p = Project::open(path.toStdString());
      stored = curationSeconds(*p);
    }
    QVERIFY(stored >= 1);
    QVERIFY(s.open(path));
    QCOMPARE(s.curationUndo()->count(), 1);  // from the journal
    QCOMPARE(s.exemplarUndo()->count(), 0);  // this session's only
    QVERIFY(s.secondsSpent() >= stored);
    QCOMPARE(bench.clusterModel()->rowCount(), 7);
    QCOMPARE(tab.panel()->model()->rowCount(), 1);
  }

  // Another connection's commit (the CLI, a job, a second window) is signalled once; the search
  // tab shows the exemplars it added and the workbench the merge it made. The window's own commits
  // are not signalled.
  void anotherConnectionsCommitIsSeen() {
    const QString path = freshProject();
    ProjectSession s;
    s.setPollInterval(50);
    Workbench bench(&s);
    SearchTab tab(&s);
    QVERIFY(s.open(path));
    QSignalSpy changed(&s, &ProjectSession::changedExternally);
    // The preview shows a still; its heatmap follows the exemplars wherever they were added.
    const QString still = m_dir.path() + "/still.png";
    {
      cv::Mat img(256, 256, CV_8UC3);
      cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(255));
      QVERIFY(cv::imwrite(still.toStdString(), img));
    }
    PreviewPanel* preview = tab.preview();
    quint64 n = preview->resultsReceived();
    preview->openFile(still);
    QVERIFY(test::waitPreviewResult(preview, n, 0));
    QVERIFY(preview->lastResult().map.empty());
    const auto seqs = sequences(path, 2);
    n = preview->resultsReceived();
    QVERIFY(tab.panel()->addSequences({seqs[0]}, false));
    QVERIFY(test::waitPreviewResult(preview, n, 0));
    QCOMPARE(preview->lastResult().exemplars, 1);
    selectClusters(bench, 0, 1);
    QVERIFY(bench.mergeSelected());
    QTest::qWait(300);
    QCOMPARE(changed.count(), 0);
    {
      auto other = Project::open(path.toStdString(), OpenMode::ReadWrite);
      addSequenceExemplars(*other, "default", seqs[1]);
    }
    QCOMPARE(s.exemplarUndo()->count(), 1);  // the tab's own add
    QTRY_COMPARE(changed.count(), 1);
    QTRY_COMPARE(tab.panel()->model()->rowCount(), 2);
    // That history was made on the search as it was: an undo would drop the other program's add.
    QCOMPARE(s.exemplarUndo()->count(), 0);
    QTRY_COMPARE_WITH_TIMEOUT(preview->lastResult().exemplars, 2, 30000);  // the heatmap fuses both
    QVERIFY(!s.changedElsewhere());
    {
      auto other = Project::open(path.toStdString(), OpenMode::ReadWrite);
      Curation c(*other);
      auto clusters = c.clusters();
      QVERIFY(clusters.size() >= 2);
      c.merge({clusters[0].id, clusters[1].id});
    }
    QTRY_COMPARE(bench.clusterModel()->rowCount(), 6);
    QCOMPARE(changed.count(), 2);
    // The workbench may look first (an edit refused because the project changed): every view
    // still hears of the change, at once.
    {
      auto other = Project::open(path.toStdString(), OpenMode::ReadWrite);
      addSequenceExemplars(*other, "default", seqs[0]);
    }
    selectClusters(bench, 0, 1);
    QVERIFY(!bench.mergeSelected());
    QVERIFY2(bench.lastError().contains("changed by another window"), qPrintable(bench.lastError()));
    QCOMPARE(changed.count(), 3);
    QCOMPARE(tab.panel()->model()->rowCount(), 3);
    // While a job of this window runs, its own commits move data_version too: the messages name
    // the job, not another program (the main window sets and clears it around every job).
    s.setRunningJob(QStringLiteral("Training (weak mode, head, up to 20 epochs)"));
    {
      auto other = Project::open(path.toStdString(), OpenMode::ReadWrite);
      Curation c(*other);
      auto clusters = c.clusters();
      QVERIFY(clusters.size() >= 2);
      c.merge({clusters[0].id, clusters[1].id});
    }
    selectClusters(bench, 0, 1);
    QVERIFY(!bench.mergeSelected());
    QVERIFY2(bench.lastError().contains("changed by the running job (Training (weak mode, head, up to 20 epochs))"),
             qPrintable(bench.lastError()));
    QVERIFY(!bench.lastError().contains("another window"));
    s.setRunningJob(QString());
    QCOMPARE(s.changedBy(), QStringLiteral("another window or program"));
  }
};

QTEST_MAIN(ProjectSessionTest)
#include "project_session_test.moc"
