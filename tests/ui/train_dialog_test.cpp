// QtTest of the training dialog (Pipeline > Train...), offscreen, on the small labelled synthetic reef
// of core/train's tests, with the fast path (classic backend, trainable head): bad input is refused
// with the training code's own message before any job; a short run plots one point per epoch and
// stores a model with its parent; a cancel stores no model, records the job as cancelled and keeps
// the checkpoint, and Resume continues that run to a model.

#include <QAction>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QDir>
#include <QMenu>
#include <QLineEdit>
#include <QMenuBar>
#include <QPushButton>
#include <QSettings>
#include <QSignalSpy>
#include <QSpinBox>
#include <QStandardPaths>
#include <QThread>
#include <QtTest>

#include <cmath>

#include "core/embed/model_blob.h"
#include "core/project/embed_service.h"
#include "core/project/model_service.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/project/train_service.h"
#include "core/train/train_data.h"
#include "core/train/triplet_net.h"
#include "core/util/job.h"
#include "core/util/json.h"
#include "tests/core/train/train_fixture.h"
#include "ui/job_runner.h"
#include "ui/main_window.h"
#include "ui/project_session.h"
#include "ui/train_dialog.h"

using namespace reef;
using namespace reef::ui;

namespace {

std::int64_t count(const std::string& path, const std::string& sql) {
  auto p = Project::open(path, OpenMode::ReadOnly);
  return p->db().queryInt(sql);
}

std::string text(const std::string& path, const std::string& sql) {
  auto p = Project::open(path, OpenMode::ReadOnly);
  auto& s = p->db().prepare(sql);
  std::string out = s.step() ? s.text(0) : std::string("<no row>");
  s.reset();
  return out;
}

// The fast settings: classic head, a few hundred triplets per epoch, two threads.
void fastHead(TrainDialog& d, int epochs, int triplets, int patience) {
  d.trainableBox()->setCurrentIndex(d.trainableBox()->findData(QStringLiteral("head")));
  d.modeBox()->setCurrentIndex(d.modeBox()->findData(QStringLiteral("weak")));
  d.epochsBox()->setValue(epochs);
  d.tripletsBox()->setValue(triplets);
  d.batchBox()->setValue(24);
  d.patienceBox()->setValue(patience);
  d.seedBox()->setValue(3);
  d.threadsBox()->setValue(2);
}

}  // namespace

class TrainDialogTest : public QObject {
  Q_OBJECT

 private:
  std::string m_dir;

 private Q_SLOTS:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);
    QSettings().clear();
    m_dir = testing::makeTempDir("train-dialog");
    QDir().mkpath(QStringLiteral(REEF_SCREENSHOT_DIR));
  }

  void menuOpensTheDialog() {
    const std::string path = testing::labelledReefCopy(m_dir);
    MainWindow w;
    QVERIFY(w.openProject(QString::fromStdString(path)));
    auto* action = w.findChild<QAction*>(QStringLiteral("train"));
    QVERIFY(action);
    action->trigger();
    auto* d = w.findChild<TrainDialog*>(QStringLiteral("trainDialog"));
    QVERIFY(d);
    // The project's models are offered as starting points; classic-v1 only where a head trains.
    const int classic = d->startBox()->findText(QStringLiteral("Model classic-v1"), Qt::MatchStartsWith);
    QVERIFY(classic >= 0);
    d->trainableBox()->setCurrentIndex(d->trainableBox()->findData(QStringLiteral("last")));
    d->startBox()->setCurrentIndex(classic);
    QVERIFY(d->startBox()->currentIndex() != classic);  // disabled for a resnet18 trunk
    d->trainableBox()->setCurrentIndex(d->trainableBox()->findData(QStringLiteral("head")));
    d->startBox()->setCurrentIndex(classic);
    QCOMPARE(d->startBox()->currentIndex(), classic);
    QCOMPARE(d->options().from, std::string("classic-v1"));
    QVERIFY(d->options().weights.empty());
    // A ResNet18 trunk: random init or a weights file (which must be named).
    d->trainableBox()->setCurrentIndex(d->trainableBox()->findData(QStringLiteral("all")));
    QVERIFY(d->options().from.empty());  // classic-v1 is not a resnet18 start
    d->startBox()->setCurrentIndex(d->startBox()->findData(QStringLiteral("random")));
    QCOMPARE(d->options().weights, std::string("random"));
    d->startBox()->setCurrentIndex(d->startBox()->findData(QStringLiteral("file")));
    QVERIFY(d->validate().contains(QStringLiteral("choose the ResNet18 weights file")));
    // setOptions shows what options() then gives back.
    TrainOptions o;
    o.mode = "clusters";
    o.trainable = "last";
    o.weights = "/nowhere/w.safetensors";
    o.epochs = 7;
    o.tripletsPerEpoch = 900;
    o.batch = 12;
    o.seed = 42;
    o.patience = 5;
    o.inputSize = 96;
    o.augment = 0;
    o.reembed = true;
    o.name = "mine";
    d->setOptions(o);
    const TrainOptions back = d->options();
    QCOMPARE(back.toJson().dump(), o.toJson().dump());
    QCOMPARE(back.reembed, true);
    QCOMPARE(back.name, std::string("mine"));
    // A new classic head's widths and start (the CLI's --head-widths and --head-init): only for the head.
    QVERIFY(!d->headWidthsBox()->isEnabled());  // "last" above
    QCOMPARE(d->options().headWidths, TrainOptions().headWidths);
    TrainOptions h;
    h.trainable = "head";
    h.headWidths = {96, 96, 48};
    h.headInit = "identity";
    d->setOptions(h);
    QVERIFY(d->headWidthsBox()->isEnabled());
    QVERIFY(d->headInitBox()->isEnabled());
    QCOMPARE(d->headWidthsBox()->text(), QStringLiteral("96,96,48"));
    QCOMPARE(d->options().toJson().dump(), h.toJson().dump());
    // The centre weighting (--centre-sigma): the default, 0 = off (no field in the record), a value.
    QVERIFY(d->centreSigmaBox()->isEnabled());
    QCOMPARE(d->centreSigmaBox()->value(), kDefaultCentreSigma);
    d->centreSigmaBox()->setValue(0);
    QCOMPARE(d->centreSigmaBox()->text(), QStringLiteral("off"));
    QVERIFY(!d->options().toJson().find("centre_sigma"));
    d->centreSigmaBox()->setValue(0.5);
    QCOMPARE(d->options().centreSigma, 0.5);
    d->centreSigmaBox()->setValue(kDefaultCentreSigma);
    d->headInitBox()->setCurrentIndex(d->headInitBox()->findData(QStringLiteral("random")));
    QCOMPARE(d->startBox()->itemText(0), QStringLiteral("Default: the classic descriptor (random head)"));
    d->headInitBox()->setCurrentIndex(d->headInitBox()->findData(QStringLiteral("auto")));
    QCOMPARE(d->startBox()->itemText(0), QStringLiteral("Default: the classic descriptor (identity head)"));
    d->headWidthsBox()->setText(QStringLiteral("32"));  // auto: too narrow for the identity, so random
    QCOMPARE(d->startBox()->itemText(0), QStringLiteral("Default: the classic descriptor (random head)"));
    QCOMPARE(d->options().headWidths, std::vector<int>({32}));
    // Bad widths are refused with the field's label, before any job.
    d->headWidthsBox()->setText(QStringLiteral("128,x"));
    QCOMPARE(d->validate(), QStringLiteral("Head widths: must be whole numbers separated by commas, such as 128,64; "
                                           "got '128,x'"));
    d->headWidthsBox()->setText(QStringLiteral("32"));
    d->headInitBox()->setCurrentIndex(d->headInitBox()->findData(QStringLiteral("identity")));
    QVERIFY2(d->validate().startsWith(QStringLiteral("Head start: identity needs head widths that pass the 48 classic "
                                                     "channels through")),
             qPrintable(d->validate()));
    d->headWidthsBox()->setText(QStringLiteral("0,64"));
    QVERIFY2(d->validate().startsWith(QStringLiteral("Head widths: values must be in [1, 4096], got 0")),
             qPrintable(d->validate()));
    // For a ResNet18 trunk the head's fields are off and not checked.
    d->trainableBox()->setCurrentIndex(d->trainableBox()->findData(QStringLiteral("last")));
    QVERIFY(!d->headWidthsBox()->isEnabled());
    QVERIFY(!d->centreSigmaBox()->isEnabled());
    QCOMPARE(d->options().headWidths, TrainOptions().headWidths);  // not the "0,64" typed above
    QVERIFY(!d->validate().contains(QStringLiteral("Head")));
    d->setOptions(o);
    // The form's ranges are TrainOptions' table's (bound once in core/util/options.h).
    const auto& table = TrainOptions::table();
    for (const auto& [box, key] : std::vector<std::pair<QSpinBox*, const char*>>{
             {d->epochsBox(), "epochs"}, {d->tripletsBox(), "triplets_per_epoch"}, {d->batchBox(), "batch"},
             {d->patienceBox(), "patience"}, {d->threadsBox(), "threads"}}) {
      QCOMPARE(box->minimum(), int(table.at(key).lo));
      QCOMPARE(box->maximum(), int(table.at(key).hi));
      QCOMPARE(box->toolTip(), QString::fromStdString(table.at(key).help));
    }
    // The core names a bad field by its key; the form words it with the field's label.
    QCOMPARE(TrainDialog::fieldLabel("triplets_per_epoch"), QStringLiteral("Triplets / epoch"));
    QCOMPARE(TrainDialog::fieldLabel("weights"), QStringLiteral("Weights file"));
    d->close();
  }

  void weakModeWithoutClassesIsRefusedBeforeAnyWork() {
    const std::string path = testing::labelledReefCopy(m_dir);
    {
      auto p = Project::open(path);
      p->db().exec("UPDATE clusters SET class_id = NULL; DELETE FROM classes;");
    }
    std::string coreMessage;
    {
      auto p = Project::open(path, OpenMode::ReadOnly);
      try {
        loadTrainData(p->db(), "weak", 0.2);
      } catch (const OptionError& e) {  // names the field: the dialog words it with its label
        coreMessage = e.worded([](const std::string& k) { return TrainDialog::fieldLabel(k).toStdString(); });
      }
    }
    QVERIFY2(coreMessage.find("no classes to train from in weak mode") != std::string::npos, coreMessage.c_str());
    QVERIFY2(coreMessage.find("(or use Mode clusters or sequences)") != std::string::npos, coreMessage.c_str());
    const std::int64_t models = count(path, "SELECT count(*) FROM models");
    JobRunner runner;
    ProjectSession dialogSession;
    QVERIFY(dialogSession.open(QString::fromStdString(path)));
    TrainDialog d(&runner, &dialogSession);
    fastHead(d, 2, 48, 2);
    QVERIFY(!d.start());
    QVERIFY(!runner.isRunning());
    QVERIFY(!d.isRunning());
    // The dialog refuses with the training code's own first reason: without LibTorch that is the
    // missing LibTorch (preflightTraining, as the CLI), else the data check's message, worded with
    // the form's labels.
    if (trainingAvailable())
      QCOMPARE(d.statusText(), QString::fromStdString(coreMessage));
    else
      QVERIFY2(d.statusText().contains(QStringLiteral("training needs LibTorch")), qPrintable(d.statusText()));
    d.resize(1180, 760);
    d.show();
    QVERIFY(d.grab().save(QStringLiteral(REEF_SCREENSHOT_DIR "/train_dialog_refused.png")));
    QCOMPARE(count(path, "SELECT count(*) FROM jobs WHERE kind = 'train'"), std::int64_t(0));
    QCOMPARE(count(path, "SELECT count(*) FROM train_runs"), std::int64_t(0));
    QCOMPARE(count(path, "SELECT count(*) FROM models"), models);
    // The same project trains in sequences mode: the refusal was the mode's, not the form's.
    d.modeBox()->setCurrentIndex(d.modeBox()->findData(QStringLiteral("sequences")));
    if (!trainingAvailable()) {
      // Without LibTorch every form is refused with that reason, before any other check.
      QVERIFY(d.validate().contains(QStringLiteral("training needs LibTorch")));
      return;
    }
    QCOMPARE(d.validate(), QString());
    // A taken model name and an evaluation folder without images are refused before any job too.
    d.findChild<QLineEdit*>(QStringLiteral("modelName"))->setText(QStringLiteral("classic-v1"));
    // Said as it is typed, before Train is pressed.
    QCOMPARE(d.statusText(), QStringLiteral("A model named 'classic-v1' exists already; choose another Model name."));
    QVERIFY(d.validate().contains(QStringLiteral("a model named 'classic-v1' exists already")));
    // The core names the field; the form words it with its own label.
    QVERIFY2(d.validate().endsWith(QStringLiteral("choose another Model name")), qPrintable(d.validate()));
    d.findChild<QLineEdit*>(QStringLiteral("modelName"))->setText(QStringLiteral("classic-v1x"));
    QCOMPARE(d.statusText(), QStringLiteral("Set the options and press Train."));  // a free name clears it
    d.findChild<QLineEdit*>(QStringLiteral("modelName"))->clear();
    d.findChild<QLineEdit*>(QStringLiteral("evalFolder"))->setText(QString::fromStdString(m_dir + "/no-such-folder"));
    QVERIFY(d.validate().contains(QStringLiteral("no-such-folder")));
    QVERIFY(!d.start());
    d.findChild<QLineEdit*>(QStringLiteral("evalFolder"))->clear();
    QCOMPARE(count(path, "SELECT count(*) FROM jobs WHERE kind = 'train'"), std::int64_t(0));
    // A starting point of the other backend is not offered.
    d.modeBox()->setCurrentIndex(d.modeBox()->findData(QStringLiteral("weak")));
    d.startBox()->setCurrentIndex(d.startBox()->findData(QStringLiteral("file")));
    QVERIFY(d.startBox()->currentData().toString() != QLatin1String("file"));  // no weights file for a head
  }

  // Tools > ResNet18 precision: three exclusive choices, remembered, and what the dialog trains with.
  void precisionChoiceIsRememberedAndUsed() {
    QSettings().remove(QStringLiteral("compute/precision"));
    MainWindow w;
    QAction* autoA = w.findChild<QAction*>(QStringLiteral("precision_auto"));
    QAction* bf16 = w.findChild<QAction*>(QStringLiteral("precision_bf16"));
    QAction* fp32 = w.findChild<QAction*>(QStringLiteral("precision_fp32"));
    QVERIFY(autoA && bf16 && fp32);
    QVERIFY(autoA->isChecked() && !bf16->isChecked());
    QVERIFY(autoA->text().contains(cpuHasBf16() ? QStringLiteral("bf16") : QStringLiteral("fp32")));
    const std::string path = testing::labelledReefCopy(m_dir);
    JobRunner runner;
    {
      ProjectSession dialogSession;
      QVERIFY(dialogSession.open(QString::fromStdString(path)));
      TrainDialog d(&runner, &dialogSession);
      QCOMPARE(QString::fromStdString(d.options().precision), QStringLiteral("auto"));
    }
    fp32->trigger();
    QVERIFY(fp32->isChecked() && !autoA->isChecked());
    QCOMPARE(QSettings().value(QStringLiteral("compute/precision")).toString(), QStringLiteral("fp32"));
    {
      ProjectSession dialogSession;
      QVERIFY(dialogSession.open(QString::fromStdString(path)));
      TrainDialog d(&runner, &dialogSession);
      QCOMPARE(QString::fromStdString(d.options().precision), QStringLiteral("fp32"));
    }
    MainWindow again;  // a new window shows the remembered choice
    QVERIFY(again.findChild<QAction*>(QStringLiteral("precision_fp32"))->isChecked());
    QSettings().remove(QStringLiteral("compute/precision"));
  }

  // The dialog reads on the window's session (no connection of its own); once that project is
  // closed it says so instead of reading another one, and refuses to start.
  void theDialogReadsOnTheSession() {
    const std::string path = testing::labelledReefCopy(m_dir);
    JobRunner runner;
    ProjectSession dialogSession;
    QVERIFY(dialogSession.open(QString::fromStdString(path)));
    TrainDialog d(&runner, &dialogSession);
    // (Without LibTorch the form is refused for that, with the project open.)
    QVERIFY2(!d.validate().contains(QStringLiteral("no longer open")), qPrintable(d.validate()));
    dialogSession.close();
    d.reload();
    QVERIFY2(d.statusText().contains(QStringLiteral("no longer open")), qPrintable(d.statusText()));
    QVERIFY2(d.validate().contains(QStringLiteral("no longer open")), qPrintable(d.validate()));
    QVERIFY(!d.start());
    QVERIFY(!runner.isRunning());
  }

  void anotherJobOfTheSharedRunnerBlocksTraining() {
    const std::string path = testing::labelledReefCopy(m_dir);
    JobRunner runner;
    ProjectSession dialogSession;
    QVERIFY(dialogSession.open(QString::fromStdString(path)));
    TrainDialog d(&runner, &dialogSession);
    QVERIFY(runner.start(QStringLiteral("other"), [](JobContext& ctx) {
      while (!ctx.cancelled()) QThread::msleep(5);
    }));
    QVERIFY(!d.startButton()->isEnabled());
    QVERIFY(!d.start());
    QVERIFY(d.statusText().contains(QStringLiteral("Another job is running")));
    QSignalSpy ended(&runner, &JobRunner::finished);
    runner.cancel();
    QVERIFY(ended.wait(10000));
    QVERIFY(d.startButton()->isEnabled());
    QCOMPARE(count(path, "SELECT count(*) FROM jobs WHERE kind = 'train'"), std::int64_t(0));
  }

  // The jobs bar names the epochs the run resolves, not the automatic 0.
  void jobTitleNamesTheResolvedEpochs() {
    TrainOptions o;
    o.trainable = "head";
    QCOMPARE(TrainDialog::jobTitle(o), QStringLiteral("Training (weak mode, head, up to 20 epochs)"));
    o.trainable = "last";
    o.mode = "sequences";
    QCOMPARE(TrainDialog::jobTitle(o), QStringLiteral("Training (sequences mode, last, up to 10 epochs)"));
    o.epochs = 3;
    QCOMPARE(TrainDialog::jobTitle(o), QStringLiteral("Training (sequences mode, last, up to 3 epochs)"));
  }

  // A shot count the validation side could not score shows "–" and says why, once per reason.
  void unscoredShotCountsSayWhy() {
    auto score = [](double a) { return Json::object().set("accuracy", a).set("std", 0.01); };
    const std::string why = "at 5 shots the exemplars cover every group <3 images>";
    Json before = Json::object().set(
        "val_sequences", Json::object().set("1-shot", score(0.5)).set("5-shot-skipped", why).set("10-shot-skipped", why));
    Json after = Json::object().set(
        "val_sequences", Json::object().set("1-shot", score(0.75)).set("5-shot-skipped", why).set("10-shot-skipped", why));
    QString notes;
    const QString rows = TrainDialog::fewShotRows(before, after, &notes);
    QVERIFY2(rows.contains(QStringLiteral("0.500")) && rows.contains(QStringLiteral("0.750")), qPrintable(rows));
    QVERIFY2(notes.contains(QStringLiteral("5-shot, 10-shot not scored: at 5 shots the exemplars cover every group "
                                           "&lt;3 images&gt;")),
             qPrintable(notes));
    QCOMPARE(notes.count(QStringLiteral("not scored")), 1);
    QVERIFY(!rows.contains(QStringLiteral("not scored")));
    // eval classify's prefix is dropped; another reason is its own line.
    after = Json::object().set("val_sequences", Json::object()
                                                    .set("1-shot", score(0.75))
                                                    .set("5-shot-skipped", "classify: none left at 5 shots")
                                                    .set("10-shot-skipped", "classify: none left at 10 shots"));
    notes.clear();
    TrainDialog::fewShotRows(before, after, &notes);
    QVERIFY2(notes.contains(QStringLiteral("5-shot not scored: none left at 5 shots")) &&
                 notes.contains(QStringLiteral("10-shot not scored: none left at 10 shots")),
             qPrintable(notes));
    // Every count scored: no note.
    Json all = Json::object().set(
        "val_sequences", Json::object().set("1-shot", score(0.5)).set("5-shot", score(0.6)).set("10-shot", score(0.7)));
    notes.clear();
    TrainDialog::fewShotRows(all, all, &notes);
    QVERIFY(notes.isEmpty());
  }

  void shortRunPlotsEveryEpochAndStoresAModel() {
    if (!trainingAvailable()) QSKIP("built without LibTorch: training is refused");
    const std::string path = testing::labelledReefCopy(m_dir);
    const std::int64_t classic = count(path, "SELECT id FROM models WHERE name = 'classic-v1'");
    QVERIFY(classic > 0);
    JobRunner runner;
    ProjectSession dialogSession;
    QVERIFY(dialogSession.open(QString::fromStdString(path)));
    TrainDialog d(&runner, &dialogSession);
    fastHead(d, 3, 240, 3);
    d.resize(1180, 760);
    d.show();
    // At every checkpoint note the curve has one loss point per epoch stored so far.
    int checkpoints = 0;
    QVector<int> lossPointsAtCheckpoint;
    QVector<TrainCurveView::Point> live;
    connect(&runner, &JobRunner::noted, this, [&](const QString& t) {
      if (!t.contains(QStringLiteral("checkpoint stored"))) return;
      ++checkpoints;
      lossPointsAtCheckpoint.push_back(d.curve()->lossPoints());
      live = d.curve()->points();
      if (checkpoints == 2) QVERIFY(d.grab().save(QStringLiteral(REEF_SCREENSHOT_DIR "/train_dialog_running.png")));
    });
    QSignalSpy done(&d, &TrainDialog::trainingFinished);
    QVERIFY(!d.searchWithButton()->isEnabled());  // no model yet
    QVERIFY(d.start());
    QVERIFY(d.isRunning());
    QVERIFY(d.cancelButton()->isEnabled());
    QVERIFY(!d.startButton()->isEnabled());
    QVERIFY(!d.searchWithButton()->isEnabled());
    QVERIFY(done.wait(150000));
    QCOMPARE(done.at(0).at(0).toBool(), true);
    const TrainReport* r = d.report();
    QVERIFY(r);
    QVERIFY(r->epochsRun >= 1);
    QCOMPARE(checkpoints, r->epochsRun);
    for (int k = 0; k < checkpoints; ++k) QCOMPARE(lossPointsAtCheckpoint[k], k + 1);
    // The live points (from the run's typed events, TrainEvent) are the run's curve.
    QCOMPARE(live.size(), static_cast<int>(r->curve.size()));
    for (int k = 0; k < live.size(); ++k) {
      const Json& c = r->curve[static_cast<size_t>(k)];
      QCOMPARE(live[k].epoch, static_cast<int>(c["epoch"].asInt()));
      QVERIFY(std::fabs(live[k].accuracy - c["val_triplet_accuracy"].asDouble()) < 1e-3);
      if (k > 0) QVERIFY(std::fabs(live[k].loss - c["loss"].asDouble()) < 1e-4);
    }
    QCOMPARE(d.curve()->lossPoints(), r->epochsRun);
    QCOMPARE(d.curve()->accuracyPoints(), r->epochsRun + 1);
    // The stored model: its row, its parent (the starting classic-v1), the run and the job.
    QCOMPARE(count(path, "SELECT count(*) FROM models WHERE id = " + std::to_string(r->modelId) +
                             " AND parent_id = " + std::to_string(classic) + " AND backend = 'classic'"),
             std::int64_t(1));
    QCOMPARE(text(path, "SELECT name FROM models WHERE id = " + std::to_string(r->modelId)), r->modelName);
    QCOMPARE(count(path, "SELECT count(*) FROM train_runs WHERE state = 'done' AND model_id = " +
                             std::to_string(r->modelId)),
             std::int64_t(1));
    QCOMPARE(text(path, "SELECT status FROM jobs WHERE kind = 'train' ORDER BY id DESC LIMIT 1"), std::string("done"));
    QVERIFY(d.resultText().contains(QString::fromStdString(r->modelName)));
    QVERIFY(d.resultText().contains(QString::number(r->valAccuracyAfter, 'f', 3)));
    QVERIFY(d.resultText().contains(QStringLiteral("5-shot")));
    QVERIFY(!d.cancelButton()->isEnabled());
    QVERIFY(d.startButton()->isEnabled());
    // Without a re-clustering searches keep their model: the result says how to search with this one,
    // and the button asks for it (MainWindow::searchWithModel, tested in search_model_test).
    QVERIFY2(d.resultText().contains(QStringLiteral("in the Model box of the Search preview tab")), qPrintable(d.resultText()));
    QVERIFY(d.searchWithButton()->isEnabled());
    QSignalSpy searchWith(&d, &TrainDialog::searchWithModel);
    d.searchWithButton()->click();
    QCOMPARE(searchWith.count(), 1);
    QCOMPARE(searchWith.at(0).at(0).toString(), QString::fromStdString(r->modelName));
    QVERIFY(d.grab().save(QStringLiteral(REEF_SCREENSHOT_DIR "/train_dialog.png")));
    // Continuing the trained head: it keeps its own layers, so the new head's fields are off and
    // their text takes no part (nor in the run's key); classic-v1 starts a new head again.
    d.reload();
    const int trained = d.startBox()->findText(QStringLiteral("Model %1").arg(QString::fromStdString(r->modelName)),
                                               Qt::MatchStartsWith);
    QVERIFY(trained >= 0);
    d.startBox()->setCurrentIndex(trained);
    QVERIFY(!d.headWidthsBox()->isEnabled());
    QVERIFY(!d.headInitBox()->isEnabled());
    d.headWidthsBox()->setText(QStringLiteral("x"));
    QCOMPARE(d.options().headWidths, TrainOptions().headWidths);
    QCOMPARE(d.options().headInit, TrainOptions().headInit);
    QVERIFY2(!d.validate().contains(QStringLiteral("Head")), qPrintable(d.validate()));
    d.startBox()->setCurrentIndex(d.startBox()->findText(QStringLiteral("Model classic-v1"), Qt::MatchStartsWith));
    QVERIFY(d.headWidthsBox()->isEnabled());
    QVERIFY(d.validate().startsWith(QStringLiteral("Head widths: must be whole numbers")));
    // Once the window has another project open, the button refuses, naming the model's project.
    QVERIFY(dialogSession.open(QString::fromStdString(testing::labelledReefCopy(m_dir))));
    QSignalSpy late(&d, &TrainDialog::searchWithModel);
    d.searchWithButton()->click();
    QCOMPARE(late.count(), 0);
    QVERIFY2(d.statusText().contains(QStringLiteral("no longer the open project")), qPrintable(d.statusText()));
    QVERIFY(d.statusText().contains(QString::fromStdString(path)));
  }

  void cancelKeepsTheProjectConsistentAndResumeFinishes() {
    if (!trainingAvailable()) QSKIP("built without LibTorch: training is refused");
    const std::string path = testing::labelledReefCopy(m_dir);
    const std::int64_t models = count(path, "SELECT count(*) FROM models");
    JobRunner runner;
    ProjectSession dialogSession;
    QVERIFY(dialogSession.open(QString::fromStdString(path)));
    TrainDialog d(&runner, &dialogSession);
    fastHead(d, 4, 480, 4);
    bool cancelAsked = false;
    auto onCheckpoint = connect(&runner, &JobRunner::noted, this, [&](const QString& t) {
      if (!cancelAsked && t.contains(QStringLiteral("checkpoint stored"))) {
        cancelAsked = true;
        d.cancel();
      }
    });
    QSignalSpy done(&d, &TrainDialog::trainingFinished);
    QVERIFY(d.start());
    QVERIFY(done.wait(150000));
    disconnect(onCheckpoint);
    QVERIFY(cancelAsked);
    QCOMPARE(done.at(0).at(0).toBool(), false);
    QCOMPARE(done.at(0).at(1).toBool(), true);
    QVERIFY(!d.report());
    // No half model; the job says cancelled; the checkpoint stays as an unfinished run.
    QCOMPARE(count(path, "SELECT count(*) FROM models"), models);
    QCOMPARE(text(path, "SELECT status FROM jobs WHERE kind = 'train' ORDER BY id DESC LIMIT 1"),
             std::string("cancelled"));
    QCOMPARE(count(path, "SELECT count(*) FROM train_runs WHERE state = 'unfinished'"), std::int64_t(1));
    const std::int64_t kept = count(path, "SELECT epoch FROM train_runs WHERE state = 'unfinished'");
    QVERIFY(kept >= 1 && kept < 4);
    QVERIFY(d.statusText().contains(QStringLiteral("Cancelled")));
    QCOMPARE(d.unfinishedRuns(), 1);

    // Resume, from a fresh dialog (as after closing it): the run's options come from the project.
    TrainDialog again(&runner, &dialogSession);  // the same window, its session still open
    QCOMPARE(again.unfinishedRuns(), 1);
    again.epochsBox()->setValue(1);  // overridden by the run's own options
    again.threadsBox()->setValue(2);
    int accuracyAtResume = -1;
    connect(&runner, &JobRunner::noted, this, [&](const QString& t) {
      if (t.startsWith(QStringLiteral("resuming training run"))) accuracyAtResume = again.curve()->accuracyPoints();
    });
    QSignalSpy done2(&again, &TrainDialog::trainingFinished);
    QVERIFY(again.resumeUnfinished());
    QCOMPARE(again.epochsBox()->value(), 4);
    QVERIFY(done2.wait(150000));
    QCOMPARE(done2.at(0).at(0).toBool(), true);
    const TrainReport* r = again.report();
    QVERIFY(r);
    QVERIFY(r->resumed);
    QCOMPARE(static_cast<std::int64_t>(r->resumedFromEpoch), kept);
    QCOMPARE(accuracyAtResume, static_cast<int>(kept) + 1);  // the checkpoint's curve, loaded
    QCOMPARE(again.curve()->lossPoints(), r->epochsRun);
    QCOMPARE(count(path, "SELECT count(*) FROM models"), models + 1);
    QCOMPARE(count(path, "SELECT count(*) FROM train_runs WHERE state = 'unfinished'"), std::int64_t(0));
    QVERIFY(count(path, "SELECT parent_id FROM models WHERE id = " + std::to_string(r->modelId)) > 0);
    QCOMPARE(again.unfinishedRuns(), 0);
  }
};

QTEST_MAIN(TrainDialogTest)
#include "train_dialog_test.moc"
