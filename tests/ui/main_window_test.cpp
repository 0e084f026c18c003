// QtTest of the main window, job runner and job panel, run under QT_QPA_PLATFORM=offscreen.

#include <QAbstractItemModelTester>
#include <QApplication>
#include <QDir>
#include <QFile>
#include <QProgressBar>
#include <QPushButton>
#include <QSettings>
#include <QSplitter>
#include <QLabel>
#include <QSignalSpy>
#include <QStandardItemModel>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QtTest>

#include <atomic>

#include "core/project/project.h"
#include "core/synth/synth.h"
#include "core/util/job.h"
#include "ui/job_panel.h"
#include "ui/job_runner.h"
#include "ui/main_window.h"
#include "ui/search_panel.h"
#include "ui/search_tab.h"
#include "tests/common/ui_fixture.h"

using namespace reef;
using namespace reef::ui;

class MainWindowTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;
  QString m_video;

  static QString summaryValue(QStandardItemModel* m, const QString& name) {
    for (int r = 0; r < m->rowCount(); ++r)
      if (m->item(r, 0)->text() == name) return m->item(r, 1)->text();
    return QString();
  }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(m_dir.isValid());
    m_video = test::startUiTestCase(m_dir.path(), 20);
  }

  // The window's size and the search tab's splitter come back in the next session (QSettings).
  void windowAndSearchSplitterAreRemembered() {
    QList<int> sizes;
    QSize size;
    {
      MainWindow w;
      w.show();
      QVERIFY(QTest::qWaitForWindowExposed(&w));
      w.resize(1111 + 100, 777);  // (the layout's minimum width may be above 1111)
      QApplication::processEvents();
      size = w.size();
      QVERIFY(size != QSize(1000, 720));  // not the first-run default
      QSplitter* split = w.searchTab()->splitter();
      QVERIFY(split);
      split->setSizes({300, 700});
      QApplication::processEvents();
      sizes = split->sizes();
      w.close();
    }
    MainWindow again;
    again.show();
    QVERIFY(QTest::qWaitForWindowExposed(&again));
    QCOMPARE(again.size(), size);
    QCOMPARE(again.searchTab()->splitter()->sizes(), sizes);
  }

  void createShowsAnEmptySummary() {
    MainWindow w;
    QAbstractItemModelTester t1(w.summaryModel(), QAbstractItemModelTester::FailureReportingMode::QtTest);
    QAbstractItemModelTester t2(w.sourcesModel(), QAbstractItemModelTester::FailureReportingMode::QtTest);
    QString path = m_dir.path() + "/a.reef";
    QVERIFY(w.createProject(path));
    QCOMPARE(w.projectPath(), QFileInfo(path).absoluteFilePath());
    QCOMPARE(summaryValue(w.summaryModel(), "Sources"), QString("0"));
    QCOMPARE(w.sourcesModel()->rowCount(), 0);
    QCOMPARE(MainWindow::recentProjects().value(0), QFileInfo(path).absoluteFilePath());
    // Creating it again fails with a message and keeps the open project.
    QVERIFY(!w.createProject(path));
    QVERIFY(w.lastError().contains("already exists"));
    QCOMPARE(w.projectPath(), QFileInfo(path).absoluteFilePath());
  }

  void openRefusesAForeignFile() {
    MainWindow w;
    QString junk = m_dir.path() + "/junk.reef";
    QFile f(junk);
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write(QByteArray(4096, 'j'));
    f.close();
    QVERIFY(!w.openProject(junk));
    QVERIFY(w.lastError().contains("not a ReefSearch project"));
    QVERIFY(w.projectPath().isEmpty());
  }

  void importRunsOnAWorkerAndUpdatesTheSummary() {
    MainWindow w;
    QAbstractItemModelTester t(w.sourcesModel(), QAbstractItemModelTester::FailureReportingMode::QtTest);
    QVERIFY(w.createProject(m_dir.path() + "/b.reef"));
    QSignalSpy finished(w.jobRunner(), &JobRunner::finished);
    QSignalSpy progress(w.jobRunner(), &JobRunner::progress);
    w.importSources({m_video});
    QVERIFY(w.jobRunner()->isRunning());
    QVERIFY(w.jobPanel()->cancelButton()->isEnabled());
    QVERIFY(finished.wait(60000));
    QCOMPARE(finished.at(0).at(0).toBool(), true);
    QVERIFY(progress.count() > 0);
    QCOMPARE(w.sourcesModel()->rowCount(), 1);
    QVERIFY(summaryValue(w.summaryModel(), "Sequences").toInt() > 0);
    QVERIFY(!w.jobPanel()->cancelButton()->isEnabled());
    QVERIFY(w.jobPanel()->log().contains("sequences"));
  }

  void cancelStopsAJobCleanly() {
    JobRunner runner;
    JobPanel panel(&runner);
    QSignalSpy finished(&runner, &JobRunner::finished);
    std::atomic<bool> started{false};
    QVERIFY(runner.start("spin", [&](JobContext& ctx) {
      started = true;
      for (;;) {
        ctx.report(1, 0, "spinning");
        ctx.checkCancelled();
        QThread::msleep(1);
      }
    }));
    QVERIFY(!runner.start("second", [](JobContext&) {}));  // one job at a time
    QTRY_VERIFY(started.load());
    QTest::mouseClick(panel.cancelButton(), Qt::LeftButton);
    QVERIFY(finished.wait(10000));
    QCOMPARE(finished.at(0).at(0).toBool(), false);
    QCOMPARE(finished.at(0).at(1).toBool(), true);
    QVERIFY(panel.log().contains("cancelled"));
  }

  void aFailingJobReportsItsMessage() {
    JobRunner runner;
    QSignalSpy finished(&runner, &JobRunner::finished);
    QVERIFY(runner.start("fail", [](JobContext&) { throw Error("the disk is full"); }));
    QVERIFY(finished.wait(10000));
    QCOMPARE(finished.at(0).at(0).toBool(), false);
    QCOMPARE(finished.at(0).at(1).toBool(), false);
    QCOMPARE(finished.at(0).at(2).toString(), QString("the disk is full"));
  }

  void badImportKeepsTheProjectUnchanged() {
    MainWindow w;
    QVERIFY(w.createProject(m_dir.path() + "/c.reef"));
    QString corrupt = m_dir.path() + "/corrupt.mp4";
    QFile f(corrupt);
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write(QByteArray(10000, 'x'));
    f.close();
    QSignalSpy finished(w.jobRunner(), &JobRunner::finished);
    w.importSources({corrupt});
    QVERIFY(finished.wait(30000));
    QCOMPARE(finished.at(0).at(0).toBool(), false);
    QVERIFY(w.lastError().contains("corrupt.mp4"));
    QCOMPARE(w.sourcesModel()->rowCount(), 0);
    // The jobs bar says the job failed, until another project is opened: then it does not go on
    // naming the last project's job; the log keeps it.
    auto* title = w.jobPanel()->findChild<QLabel*>(QStringLiteral("jobTitle"));
    QVERIFY(title);
    QVERIFY2(title->text().startsWith(QStringLiteral("Failed:")), qPrintable(title->text()));
    QVERIFY(w.createProject(m_dir.path() + "/c2.reef"));
    QCOMPARE(title->text(), QStringLiteral("No job running"));
    QVERIFY(w.jobPanel()->log().contains("failed:"));
    QVERIFY(w.jobPanel()->log().contains("c2.reef"));
  }

  void demoBuildsOpensAndIsScreenshotted() {
    MainWindow w;
    w.resize(1000, 720);
    w.show();
    QSignalSpy opened(&w, &MainWindow::projectOpened);
    QString dir = m_dir.path() + "/demo";
    QDir().mkpath(dir);
    w.buildDemo(dir, false);
    QVERIFY(opened.wait(600000));  // ~10 s in release; sanitizer builds (Debug + ASan) are far slower
    QCOMPARE(w.projectPath(), QFileInfo(dir + "/demo.reef").absoluteFilePath());
    QVERIFY(summaryValue(w.summaryModel(), "Patches").toInt() > 0);
    QCOMPARE(w.sourcesModel()->rowCount(), 1);
    QString out = QString(REEF_SCREENSHOT_DIR) + "/main_window_demo.png";
    QDir().mkpath(REEF_SCREENSHOT_DIR);
    QVERIFY(w.grab().save(out));
    QVERIFY(QFileInfo(out).size() > 1000);
  }
};

QTEST_MAIN(MainWindowTest)
#include "main_window_test.moc"
