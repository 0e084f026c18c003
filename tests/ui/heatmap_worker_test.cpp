// QtTest of the live preview's worker (ui/heatmap_worker.h) on its own: reading ahead while the
// requests step forward gives exactly the frames and heatmaps read one by one.

#include <QtTest>

#include <opencv2/imgproc.hpp>

#include "core/project/project.h"
#include "core/project/search_service.h"
#include "core/store/database.h"
#include "core/video/frame_source.h"
#include "tests/common/ui_fixture.h"
#include "ui/heatmap_worker.h"

using namespace reef;
using namespace reef::ui;

class HeatmapWorkerTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;
  QString m_template;
  QString m_video;
  int m_counter = 0;

  QString freshProject() { return test::copyProject(m_dir.path(), m_template, m_counter); }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(m_dir.isValid());
    m_video = test::startUiTestCase(m_dir.path(), 30);
    m_template = m_dir.path() + "/template.reef";
    test::writeClusteredProject(m_template, m_video, 4, 8);
  }

  // Stepping forward, the worker reads and fits the next frame while it describes the current one:
  // the frames and heatmaps are exactly those read one by one, and a seek reads its own frame.
  void previewReadsAheadWhileStepping() {
    QString path = freshProject();
    {
      auto p = Project::open(path.toStdString());
      addSequenceExemplars(*p, "default", p->db().queryInt("SELECT id FROM sequences ORDER BY length DESC, id LIMIT 1"));
    }
    PreviewSource src;
    src.path = m_video;
    src.kind = QStringLiteral("video");
    src.sourceId = 1;
    auto collect = [&](const QVector<qint64>& order) {
      HeatmapWorker worker;
      worker.setProject(path);
      QMap<qint64, HeatmapFrame> got;
      int results = 0;
      connect(&worker, &HeatmapWorker::ready, &worker, [&](const HeatmapFrame& r) {
        got.insert(r.frameIndex, r);
        ++results;
      });
      for (qint64 i : order) {
        const int before = results;
        worker.request(src, i);
        if (!QTest::qWaitFor([&] { return results > before; }, 30000)) break;
      }
      return got;
    };
    const QVector<qint64> forward{0, 1, 2, 3, 4, 5, 7, 9, 11, 2};  // steps of 1, then 2, then a seek back
    const auto ahead = collect(forward);
    QCOMPARE(ahead.size(), 9);  // frame 2 twice
    // Never stepping forward: nothing is read ahead.
    const auto single = collect({11, 9, 7, 5, 4, 3, 2, 1, 0});
    QCOMPARE(single.size(), 9);
    VideoFrameReader reader(m_video.toStdString());
    for (qint64 i : forward) {
      const HeatmapFrame& a = ahead[i];
      QVERIFY2(a.error.isEmpty() && a.searchMessage.isEmpty(), qPrintable(a.error + a.searchMessage));
      QVERIFY(!single[i].readAhead);
      cv::Mat direct;
      QVERIFY(reader.read(i, direct));
      cv::Mat rgb;
      cv::cvtColor(direct, rgb, cv::COLOR_BGR2RGB);
      const QImage expect = QImage(rgb.data, rgb.cols, rgb.rows, static_cast<int>(rgb.step), QImage::Format_RGB888)
                                .convertToFormat(QImage::Format_RGB32);
      QVERIFY2(a.frame == expect, qPrintable(QStringLiteral("frame %1").arg(i)));
      QVERIFY(!a.map.empty());
      QCOMPARE(cv::norm(a.map, single[i].map, cv::NORM_INF), 0.0);
    }
    // Read ahead: each frame after a forward step that repeats the one before (2-5 by 1, 9 and 11
    // by 2); not 0 and 1, not 7 (the step changed), not the seek back to 2 (its last answer).
    for (qint64 i : {3, 4, 5, 9, 11}) QVERIFY2(ahead[i].readAhead, qPrintable(QStringLiteral("frame %1").arg(i)));
    for (qint64 i : {0, 1, 7, 2}) QVERIFY2(!ahead[i].readAhead, qPrintable(QStringLiteral("frame %1").arg(i)));
  }

};

QTEST_MAIN(HeatmapWorkerTest)
#include "heatmap_worker_test.moc"
