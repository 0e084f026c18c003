// QtTest of the evaluation report (Tools > Evaluate...), offscreen: the classify evaluation runs as a
// job on a tiny generated ImageFolder; the table and the confusion picture show its result.

#include <QAction>
#include <QDialog>
#include <QDir>
#include <QSettings>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QtTest>

#include <opencv2/imgcodecs.hpp>

#include "core/eval/classify.h"
#include "ui/eval_report.h"
#include "ui/main_window.h"

using namespace reef;
using namespace reef::ui;

class EvalReportTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;
  QString m_folder;

  EvalReport* openReport(MainWindow& w) {
    QAction* a = w.findChild<QAction*>(QStringLiteral("evaluate"));
    if (!a) return nullptr;
    a->trigger();
    auto* dialog = w.findChild<QDialog*>(QStringLiteral("evalDialog"));
    return dialog ? dialog->findChild<EvalReport*>() : nullptr;
  }

 private Q_SLOTS:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);
    QSettings().clear();
    QVERIFY(m_dir.isValid());
    m_folder = m_dir.path() + "/patches";
    // Three noisy colour classes of 8 patches, and "tiny" with 3 (skipped at 3 shots).
    const cv::Scalar base[] = {{40, 40, 200}, {40, 190, 50}, {200, 60, 40}, {128, 128, 128}};
    const char* names[] = {"coral", "sand", "water", "tiny"};
    for (int c = 0; c < 4; ++c) {
      QDir().mkpath(m_folder + "/" + names[c]);
      for (int i = 0; i < (c == 3 ? 3 : 8); ++i) {
        cv::Mat img(96, 96, CV_8UC3, base[c]), noise(96, 96, CV_8UC3), out;
        cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(25));
        cv::add(img, noise, out, cv::noArray(), CV_8UC3);
        QVERIFY(cv::imwrite((m_folder + "/" + names[c] + "/p" + QString::number(i) + ".png").toStdString(), out));
      }
    }
  }

  void menuActionRunsTheEvaluationAndShowsTheTables() {
    MainWindow w;
    w.show();
    EvalReport* report = openReport(w);
    QVERIFY(report);
    report->setPatchFolder(m_folder);
    report->setBackend(QStringLiteral("classic"));
    report->setShots(QStringLiteral("1,3"));
    report->setRepeats(4);
    QSignalSpy spy(report, &EvalReport::evaluated);
    QVERIFY(report->run());
    QVERIFY(spy.wait(120000));
    QCOMPARE(spy.at(0).at(0).toBool(), true);
    const ClassifyResult* r = report->result();
    QVERIFY(r);
    QCOMPARE(static_cast<int>(r->classes.size()), 4);
    // The table: one row per shot count, the model, the shots and the (perfect) scores.
    QTableWidget* t = report->table();
    QCOMPARE(t->rowCount(), 2);
    QCOMPARE(t->item(0, 0)->text(), QStringLiteral("classic-v1"));
    QCOMPARE(t->item(0, 1)->text(), QStringLiteral("1"));
    QCOMPARE(t->item(1, 1)->text(), QStringLiteral("3"));
    QCOMPARE(t->item(0, 2)->text(), QStringLiteral("1.000 ± 0.000"));
    // 1 shot: every patch but the 4 exemplars is a query (27 patches - 4).
    QCOMPARE(t->item(0, 7)->text(), QStringLiteral("23"));
    // 3 shots: "tiny" is skipped; 3 x (8 - 3) queries.
    QCOMPARE(t->item(1, 7)->text(), QStringLiteral("15"));
    QVERIFY2(report->statusText().contains(QStringLiteral("tiny skipped at 3 shots")), qPrintable(report->statusText()));
    // The confusion picture of 1 shot: diagonal cells dark (all of the row), off-diagonal white.
    QStringList classes;
    for (const auto& c : r->classes) classes << QString::fromStdString(c);
    const QImage img = report->confusionImage();
    QVERIFY(!img.isNull());
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        const QRect cell = EvalReport::confusionCellRect(classes, i, j);
        QVERIFY(img.rect().contains(cell));
        const QColor c = img.pixelColor(cell.left() + 3, cell.top() + 3);  // a corner: no digit there
        const qint64 count = r->results[0].confusion[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
        if (i == j) {
          QCOMPARE(count, static_cast<qint64>(4 * (classes[i] == "tiny" ? 2 : 7)));  // 4 repeats x its queries
          QVERIFY2(c.red() < 40 && c.blue() > 90, qPrintable(c.name()));
        } else {
          QCOMPARE(count, static_cast<qint64>(0));
          QCOMPARE(c, QColor(Qt::white));
        }
      }
    QDir().mkpath(REEF_SCREENSHOT_DIR);
    QVERIFY(w.findChild<QDialog*>(QStringLiteral("evalDialog"))->grab().save(QString(REEF_SCREENSHOT_DIR) + "/eval_report.png"));
    QVERIFY(img.save(QString(REEF_SCREENSHOT_DIR) + "/eval_confusion.png"));
  }

  void confusionColoursFollowTheRowShare() {
    const QStringList classes = {"a", "b"};
    const QImage img = EvalReport::renderConfusion(classes, {{3, 1}, {0, 0}}, QStringLiteral("t"));
    auto at = [&](int i, int j) {
      const QRect r = EvalReport::confusionCellRect(classes, i, j);
      return img.pixelColor(r.left() + 3, r.top() + 3);
    };
    QVERIFY(at(0, 0).red() < at(0, 1).red());  // 0.75 of the row is darker than 0.25
    QVERIFY(at(0, 1).red() < 255);
    QCOMPARE(at(1, 0), QColor(Qt::white));     // an empty row stays white
  }

  void badFolderSaysWhy() {
    MainWindow w;
    EvalReport* report = openReport(w);
    QVERIFY(report);
    QDir().mkpath(m_dir.path() + "/empty");
    report->setPatchFolder(m_dir.path() + "/empty");
    report->setBackend(QStringLiteral("classic"));
    QSignalSpy spy(report, &EvalReport::evaluated);
    QVERIFY(report->run());
    QVERIFY(spy.wait(60000));
    QCOMPARE(spy.at(0).at(0).toBool(), false);
    QVERIFY2(report->statusText().contains(m_dir.path() + "/empty"), qPrintable(report->statusText()));
    report->setShots(QStringLiteral("0"));
    QVERIFY(!report->run());
  }
};

QTEST_MAIN(EvalReportTest)
#include "eval_report_test.moc"
