// QtTest of File > Import labelled patches (offscreen): the dialog refuses what the core refuses
// with the core's message, and the main window's job imports an ImageFolder made here into the
// open project (classes, a reviewed cluster per class, the workbench's clustering).

#include <QAction>
#include <QDir>
#include <QFile>
#include <QMenu>
#include <QMenuBar>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QtTest>

#include <opencv2/imgcodecs.hpp>

#include "core/project/project.h"
#include "core/store/database.h"
#include <QDialogButtonBox>
#include <QPushButton>
#include "ui/import_labels_dialog.h"
#include "ui/job_runner.h"
#include "ui/main_window.h"

using namespace reef;
using namespace reef::ui;

class ImportLabelsDialogTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void refusesWhatTheCoreRefuses() {
    QTemporaryDir tmp;
    QVERIFY(tmp.isValid());
    const QString csv = tmp.path() + QStringLiteral("/a.csv"), folder = tmp.path() + QStringLiteral("/folder");
    QFile f(csv);
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write("Name,Row,Column,Label\n");
    f.close();
    QVERIFY(QDir().mkpath(folder));
    ImportLabelsDialog d;
    QVERIFY(!d.problem().isEmpty());  // nothing chosen yet
    d.setCoralNet(csv, QString());
    QVERIFY2(d.problem().contains(QStringLiteral("images")), qPrintable(d.problem()));
    d.setCoralNet(csv, tmp.path(), 128, true);
    QVERIFY2(d.problem().isEmpty(), qPrintable(d.problem()));
    const LabelImportOptions o = d.options();
    QCOMPARE(QString::fromStdString(o.border), QStringLiteral("pad"));
    QCOMPARE(o.patchSize, 128);
    QVERIFY(o.imageFolder.empty());
    // A path that is not there is said as it is typed, and Import is not offered.
    d.setCoralNet(tmp.path() + QStringLiteral("/none.csv"), tmp.path());
    QVERIFY2(d.problem().endsWith(QStringLiteral("none.csv: no such file or folder.")), qPrintable(d.problem()));
    d.setCoralNet(csv, tmp.path() + QStringLiteral("/no-images"));
    QVERIFY2(d.problem().endsWith(QStringLiteral("no-images: no such folder.")), qPrintable(d.problem()));
    d.setImageFolder(tmp.path() + QStringLiteral("/nope"));
    QVERIFY2(d.problem().endsWith(QStringLiteral("nope: no such folder.")), qPrintable(d.problem()));
    auto* ok = d.findChild<QDialogButtonBox*>()->button(QDialogButtonBox::Ok);
    QVERIFY(!ok->isEnabled());
    d.setImageFolder(folder, QStringLiteral("^([a-z]+)_"));
    QVERIFY(d.problem().isEmpty());
    QVERIFY(ok->isEnabled());
    QCOMPARE(QString::fromStdString(d.options().groupBy), QStringLiteral("^([a-z]+)_"));
    QVERIFY(d.options().coralnet.empty());
    // The fields of an earlier import come back (the main window reopens the dialog with them).
    ImportLabelsDialog again;
    LabelImportOptions last = d.options();
    last.encoding = "png";
    again.setOptions(last);
    QCOMPARE(QString::fromStdString(again.options().encoding), QStringLiteral("png"));
    QCOMPARE(QString::fromStdString(again.options().imageFolder), folder);
    QCOMPARE(QString::fromStdString(again.options().groupBy), QStringLiteral("^([a-z]+)_"));
  }

  void mainWindowImportsAnImageFolder() {
    QTemporaryDir tmp;
    QVERIFY(tmp.isValid());
    const QString root = tmp.path() + QStringLiteral("/labels");
    for (const char* cls : {"coral", "sand"})
      for (int i = 0; i < 4; ++i) {
        QDir().mkpath(root + "/" + cls);
        cv::Mat m(40, 40, CV_8UC3, cv::Scalar(cls[0] == 'c' ? 200 : 30, 10 * i, 90));
        cv::imwrite((root + "/" + cls + "/p" + QString::number(i) + ".png").toStdString(), m);
      }
    const std::string path = (tmp.path() + QStringLiteral("/p.reef")).toStdString();
    Project::create(path).reset();
    MainWindow w;
    QVERIFY(w.openProject(QString::fromStdString(path)));
    QAction* action = nullptr;
    for (QAction* a : w.menuBar()->actions())
      if (a->menu())
        for (QAction* b : a->menu()->actions())
          if (b->text().contains(QStringLiteral("Labelled Patches"))) action = b;
    QVERIFY2(action, "File > Import Labelled Patches... exists");
    QVERIFY(action->isEnabled());
    LabelImportOptions o;
    o.imageFolder = root.toStdString();
    JobRunner* runner = w.jobRunner();
    QVERIFY(runner);
    QSignalSpy done(runner, &JobRunner::finished);
    w.importLabels(o);
    QVERIFY(done.wait(30000));
    QVERIFY(done.at(0).at(0).toBool());
    auto p = Project::open(path, OpenMode::ReadOnly);
    QCOMPARE(p->db().queryInt("SELECT count(*) FROM classes"), std::int64_t(2));
    QCOMPARE(p->db().queryInt("SELECT count(*) FROM clusters c JOIN clusterings g ON g.id = c.clustering_id WHERE "
                              "g.is_current = 1 AND c.reviewed = 1 AND c.class_id IS NOT NULL"),
             std::int64_t(2));
    QCOMPARE(p->db().queryInt("SELECT count(*) FROM patches"), std::int64_t(8));
  }

  void tracksPageGivesViameOrBiigleWithMedia() {
    QTemporaryDir tmp;
    QVERIFY(tmp.isValid());
    auto touch = [&](const QString& name) {
      QFile f(tmp.path() + "/" + name);
      if (!f.open(QIODevice::WriteOnly)) return QString();
      return tmp.path() + "/" + name;
    };
    const QString tracks = touch(QStringLiteral("tracks.csv")), report = touch(QStringLiteral("report.csv")),
                  dive = touch(QStringLiteral("dive.mp4")), images = tmp.path() + QStringLiteral("/images");
    QVERIFY(QDir().mkpath(images));
    ImportLabelsDialog d;
    d.setTracks(false, tracks, QString());
    QVERIFY2(d.problem().contains(QStringLiteral("video or image folder")), qPrintable(d.problem()));
    d.setTracks(true, report, dive);
    QVERIFY2(d.problem().isEmpty(), qPrintable(d.problem()));
    QCOMPARE(QString::fromStdString(d.options().biigle), report);
    QCOMPARE(QString::fromStdString(d.options().media), dive);
    QVERIFY(d.options().viame.empty() && d.options().coralnet.empty());
    d.setTracks(true, report, tmp.path() + QStringLiteral("/gone.mp4"));
    QVERIFY2(d.problem().endsWith(QStringLiteral("gone.mp4: no such file or folder.")), qPrintable(d.problem()));
    d.setTracks(false, tracks, images);
    QVERIFY2(d.problem().isEmpty(), qPrintable(d.problem()));
    QCOMPARE(QString::fromStdString(d.options().viame), tracks);
    QVERIFY(d.options().biigle.empty());
  }

  // A DIVE-style VIAME CSV on two images comes in through the main window's job as one two-patch
  // track and one single; File > Export Labels... in the VIAME format writes them back out.
  void mainWindowImportsViameTracksAndExportsThem() {
    QTemporaryDir tmp;
    QVERIFY(tmp.isValid());
    const QString images = tmp.path() + QStringLiteral("/images");
    QDir().mkpath(images);
    for (int k = 0; k < 2; ++k)
      cv::imwrite((images + "/img" + QString::number(k) + ".png").toStdString(), cv::Mat(120, 160, CV_8UC3, cv::Scalar(20, 60 * k, 90)));
    const QString csv = tmp.path() + QStringLiteral("/tracks.csv");
    QFile f(csv);
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write("# 1: Detection or Track-id,2: Video or Image Identifier,3: Unique Frame Identifier\n"
            "4,img0.png,0,10,10,50,50,1,-1,Fish,0.9\n4,img1.png,1,12,10,52,50,1,-1,Fish,0.8\n"
            "5,img1.png,1,80,40,120,90,1,-1,Coral,1\n");
    f.close();
    const std::string path = (tmp.path() + QStringLiteral("/p.reef")).toStdString();
    Project::create(path).reset();
    MainWindow w;
    QVERIFY(w.openProject(QString::fromStdString(path)));
    LabelImportOptions o;
    o.viame = csv.toStdString();
    o.media = images.toStdString();
    QSignalSpy done(w.jobRunner(), &JobRunner::finished);
    w.importLabels(o);
    QVERIFY(done.wait(30000));
    QVERIFY(done.at(0).at(0).toBool());
    {
      auto p = Project::open(path, OpenMode::ReadOnly);
      QCOMPARE(p->db().queryInt("SELECT count(*) FROM sequences"), std::int64_t(2));
      QCOMPARE(p->db().queryInt("SELECT count(*) FROM patches"), std::int64_t(3));
      QCOMPARE(p->db().queryInt("SELECT max(length) FROM sequences"), std::int64_t(2));
    }
    const QString out = tmp.path() + QStringLiteral("/out.viame.csv");
    w.exportLabels(QStringLiteral("viame"), out);
    QVERIFY(done.wait(30000));
    QVERIFY(done.at(1).at(0).toBool());
    QFile back(out);
    QVERIFY(back.open(QIODevice::ReadOnly));
    const QString text = QString::fromUtf8(back.readAll());
    QVERIFY2(text.startsWith(QStringLiteral("# 1: Detection or Track-id")), qPrintable(text));
    QCOMPARE(text.count(QStringLiteral(",img1.png,1,")), 2);
    QCOMPARE(text.count(QStringLiteral(",Fish,1,")), 2);
  }

  // Pipeline > Import Shards...: two shard projects (a source with one sequence of one patch each)
  // are added to the open project by the main window's job; a shard whose source is already there
  // is refused and changes nothing.
  void mainWindowImportsShards() {
    QTemporaryDir tmp;
    QVERIFY(tmp.isValid());
    QStringList shards;
    for (int k = 0; k < 2; ++k) {
      const std::string path = (tmp.path() + QStringLiteral("/shard%1.reef").arg(k)).toStdString();
      auto p = Project::create(path);
      Database& db = p->db();
      db.prepare("INSERT INTO sources(path, kind, width, height, fps, frame_count, frames_sampled) VALUES (?, 'video', 64, 48, 10, 5, 5)")
          .bind(1, "/survey/dive" + std::to_string(k) + ".mp4")
          .run();
      db.exec("INSERT INTO sequences(source_id, kind, first_frame, last_frame, length) VALUES (1, 'tracked', 0, 0, 1)");
      db.exec("INSERT INTO patches(sequence_id, ord, frame_index, x, y, w, h, encoding, image) VALUES (1, 0, 0, 0, 0, 8, 8, 'png', x'00')");
      shards << QString::fromStdString(path);
    }
    const std::string target = (tmp.path() + QStringLiteral("/survey.reef")).toStdString();
    Project::create(target).reset();
    MainWindow w;
    QVERIFY(w.openProject(QString::fromStdString(target)));
    QSignalSpy done(w.jobRunner(), &JobRunner::finished);
    w.importShards(shards);
    QVERIFY(done.wait(30000));
    QVERIFY(done.at(0).at(0).toBool());
    {
      auto p = Project::open(target, OpenMode::ReadOnly);
      QCOMPARE(p->db().queryInt("SELECT count(*) FROM sources"), std::int64_t(2));
      QCOMPARE(p->db().queryInt("SELECT count(*) FROM patches"), std::int64_t(2));
    }
    w.importShards({shards[0]});
    QVERIFY(done.wait(30000));
    QVERIFY(!done.at(1).at(0).toBool());
    auto p = Project::open(target, OpenMode::ReadOnly);
    QCOMPARE(p->db().queryInt("SELECT count(*) FROM sources"), std::int64_t(2));
  }
};

QTEST_MAIN(ImportLabelsDialogTest)
#include "import_labels_dialog_test.moc"
