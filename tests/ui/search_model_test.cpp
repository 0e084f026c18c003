// QtTest of a search's model: the search panel's Model box (the clustering's by default, any classic
// or resnet18 model of the project on request), the preview and the stored settings following it,
// undo, the main window's searchWithModel (the train dialog's "Search with this model"), and stored
// choices the search cannot use shown with the reason.

#include <QComboBox>
#include <QLabel>
#include <QStatusBar>
#include <QTemporaryDir>
#include <QUndoStack>
#include <QtTest>

#include <opencv2/core.hpp>

#include "core/project/project.h"
#include "core/project/search_service.h"
#include "core/store/database.h"
#include "tests/common/model_fixture.h"
#include "tests/common/ui_fixture.h"
#include "tests/ui/search_fixture.h"
#include "ui/main_window.h"
#include "ui/preview_view.h"
#include "ui/project_session.h"
#include "ui/search_panel.h"
#include "ui/search_tab.h"

using namespace reef;
using namespace reef::ui;
using test::kRegionA;
using test::openOnSearch;

class SearchModelTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;
  QString m_template;
  int m_counter = 0;

  QString freshProject() { return test::copyProject(m_dir.path(), m_template, m_counter); }
  static bool waitResult(PreviewPanel* p, quint64 since, qint64 frame = -1, int timeoutMs = 30000) {
    return test::waitPreviewResult(p, since, frame, timeoutMs);
  }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(m_dir.isValid());
    const QString video = test::startUiTestCase(m_dir.path(), 30);
    m_template = m_dir.path() + "/template.reef";
    test::writeClusteredProject(m_template, video, 4, 8);
    if (QTest::currentTestFailed()) return;
    test::writeTestImage(m_dir.path() + "/pasted.png");
  }

  // The search's model is chosen in the panel: the clustering's by default, any model of the
  // project (a trained classic head here) on request; the preview and the stored settings follow, and
  // undo puts the clustering's back.
  void previewUsesTheChosenModel() {
    QString path = freshProject();
    {
      auto p = Project::open(path.toStdString());
      test::insertClassicHeadModel(p->db(), "taught", test::randomClassicHead(5));
    }
    MainWindow w;
    QVERIFY(openOnSearch(w, path));
    PreviewPanel* preview = w.searchTab()->preview();
    SearchPanel* panel = w.searchTab()->panel();
    QComboBox* choice = panel->modelChoice();
    QCOMPARE(choice->currentData().toString(), QString());
    QVERIFY2(choice->currentText().contains(QStringLiteral("classic-v1")), qPrintable(choice->currentText()));
    const int taught = choice->findData(QStringLiteral("taught"));
    QVERIFY(taught > 0);
    QVERIFY2(choice->itemText(taught).contains(QStringLiteral("classic")), qPrintable(choice->itemText(taught)));
    quint64 n = preview->resultsReceived();
    preview->openFile(m_dir.path() + "/pasted.png");
    QVERIFY(waitResult(preview, n, 0));
    n = preview->resultsReceived();
    preview->view()->setSelection(kRegionA);
    QVERIFY(preview->requestBoxExemplar(false));
    QVERIFY(waitResult(preview, n, 0));
    QCOMPARE(preview->lastResult().model, QStringLiteral("classic-v1"));
    const cv::Mat before = preview->lastResult().map.clone();
    QVERIFY(!before.empty());

    n = preview->resultsReceived();
    QVERIFY(panel->setModelName(QStringLiteral("taught")));
    QVERIFY(waitResult(preview, n, 0));
    QCOMPARE(preview->lastResult().model, QStringLiteral("taught"));
    QVERIFY2(!preview->lastResult().map.empty(), qPrintable(preview->lastResult().searchMessage));
    QVERIFY(cv::norm(preview->lastResult().map, before, cv::NORM_INF) > 1e-3);  // another operator, another map
    {
      auto p = Project::open(path.toStdString(), OpenMode::ReadOnly);
      QCOMPARE(QString::fromStdString(searchSettings(*p, "default").model), QStringLiteral("taught"));
      QCOMPARE(QString::fromStdString(resolveSearchModel(*p, "default").name), QStringLiteral("taught"));
    }
    QVERIFY(!panel->setModelName(QStringLiteral("nope")));
    QCOMPARE(choice->currentData().toString(), QStringLiteral("taught"));

    n = preview->resultsReceived();
    panel->undoStack()->undo();
    QCOMPARE(choice->currentData().toString(), QString());
    QVERIFY(waitResult(preview, n, 0));
    QCOMPARE(preview->lastResult().model, QStringLiteral("classic-v1"));
    {
      auto p = Project::open(path.toStdString(), OpenMode::ReadOnly);
      QCOMPARE(QString::fromStdString(searchSettings(*p, "default").model), QString());
    }
    // The train dialog's "Search with this model" (the window's searchWithModel) from another tab.
    w.showWorkbench(true);
    QVERIFY(w.searchWithModel(QStringLiteral("taught")));
    QCOMPARE(choice->currentData().toString(), QStringLiteral("taught"));
    QVERIFY(w.searchTab()->isVisible());
    QVERIFY(!w.searchWithModel(QStringLiteral("nope")));
    QCOMPARE(choice->currentData().toString(), QStringLiteral("taught"));
    QVERIFY(w.searchWithModel(QStringLiteral("taught")));  // already: nothing to undo, and it says so
    QVERIFY(w.statusBar()->currentMessage().contains(QStringLiteral("already")));

    // A stored choice the search cannot use (set before the check, or by another program) is shown
    // with the reason, and the search's other settings still save.
    auto storeModel = [&](const char* name) {
      Database db(path.toStdString(), OpenMode::ReadWrite);
      db.exec(std::string("UPDATE searches SET model = '") + name + "' WHERE name = 'default'");
    };
    {
      Database db(path.toStdString(), OpenMode::ReadWrite);
      db.exec("INSERT INTO models(name, backend, params) VALUES ('outside', 'synthetic', '{}')");
    }
    storeModel("outside");
    panel->reload();
    QVERIFY2(choice->currentText().contains(QStringLiteral("stored embeddings only")), qPrintable(choice->currentText()));
    QCOMPARE(choice->findData(QStringLiteral("outside")), choice->currentIndex());
    auto* problem = panel->findChild<QLabel*>(QStringLiteral("searchModelProblem"));
    QVERIFY(problem);
    QVERIFY2(problem->isVisible() && problem->text().contains(QStringLiteral("stored embeddings only")),
             qPrintable(problem->text()));
    QVERIFY2(panel->setNegativeGain(1.75), qPrintable(panel->lastError()));
    storeModel("gone");
    panel->reload();
    QVERIFY2(choice->currentText().contains(QStringLiteral("not in the project")), qPrintable(choice->currentText()));
    QVERIFY(problem->isVisible());
    QVERIFY2(panel->setNegativeGain(2.0), qPrintable(panel->lastError()));
    {
      auto p = Project::open(path.toStdString(), OpenMode::ReadOnly);
      QCOMPARE(searchSettings(*p, "default").negativeGain, 2.0);
      QCOMPARE(QString::fromStdString(searchSettings(*p, "default").model), QStringLiteral("gone"));
    }
    QVERIFY(panel->setModelName(QStringLiteral("taught")));  // a usable one clears the problem
    QVERIFY(!problem->isVisible());

    // Back on the clustering's model: another program gives the current clustering another model.
    // The preview follows it, and the search's undo history stays (the search itself is unchanged).
    n = preview->resultsReceived();
    QVERIFY(panel->setModelName(QString()));
    QVERIFY(waitResult(preview, n, 0));
    QCOMPARE(preview->lastResult().model, QStringLiteral("classic-v1"));
    const int steps = panel->undoStack()->count();
    QVERIFY(steps > 0);
    {
      Database db(path.toStdString(), OpenMode::ReadWrite);
      db.exec("UPDATE clusterings SET model_id = (SELECT id FROM models WHERE name = 'taught') WHERE is_current = 1");
    }
    n = preview->resultsReceived();
    QVERIFY(w.session()->checkNow());
    QCOMPARE(panel->resolvedModel(), QStringLiteral("taught"));
    QVERIFY(choice->currentText().contains(QStringLiteral("the clustering's (taught)")));
    QVERIFY(waitResult(preview, n, 0));
    QCOMPARE(preview->lastResult().model, QStringLiteral("taught"));
    QCOMPARE(panel->undoStack()->count(), steps);
  }
};

QTEST_MAIN(SearchModelTest)
#include "search_model_test.moc"
