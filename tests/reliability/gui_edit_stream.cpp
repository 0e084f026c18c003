// reef_gui_edit_stream PROJECT.reef LOG SEED STEPS
//
// The crash-safety harness's GUI writer: the merge workbench (reef::ui::Workbench, offscreen) on
// the project, driven by QTest key clicks as a person would drive it: select tiles and press M
// (merge), select sequences and press N (move to a new cluster), digits (assign a class; classes are
// made with the workbench's createClass), Return (reviewed + next), J (discard/restore), Ctrl+Z and
// Ctrl+Shift+Z (undo, redo). After each key click returned, one state line is appended to LOG and
// fsynced (tests/reliability/state_line.h, the same format as reef_edit_stream), so
// kill_harness.py --kinds gui can SIGKILL it and check that every edit whose key click returned is
// in the project and none is half there. Choices depend only on SEED and the project's state, so a
// replay on a fresh copy retraces the run.
//
// Exit codes: 0 done, 1 an unexpected error (message on stderr), 2 usage.

#include <QApplication>
#include <QItemSelectionModel>
#include <QListView>
#include <QSortFilterProxyModel>
#include <QtTest>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "core/project/curation.h"
#include "tests/reliability/state_line.h"
#include "ui/cluster_models.h"
#include "ui/project_session.h"
#include "tests/common/ui_fixture.h"
#include "ui/workbench.h"

using namespace reef;
using namespace reef::ui;

namespace {

void selectRows(Workbench& w, const std::vector<int>& rows) {
  test::selectRows(w.clusterView(), w.clusterProxy(), QVector<int>(rows.begin(), rows.end()));
}

}  // namespace

int main(int argc, char** argv) {
  qputenv("QT_QPA_PLATFORM", "offscreen");
  QApplication app(argc, argv);
  if (argc != 5) {
    std::fprintf(stderr, "usage: reef_gui_edit_stream PROJECT.reef LOG SEED STEPS\n");
    return 2;
  }
  const std::string path = argv[1], logPath = argv[2];
  const unsigned long seed = std::strtoul(argv[3], nullptr, 10);
  const long steps = std::strtol(argv[4], nullptr, 10);
  try {
    int fd = reef::testing::openLog(logPath);
    ProjectSession session;
    Workbench w(&session);
    w.resize(1200, 800);
    w.show();
    QApplication::setActiveWindow(&w);
    w.activateWindow();
    REEF_CHECK(QTest::qWaitForWindowActive(&w), "the workbench window did not become active (shortcuts need it)");
    REEF_CHECK(session.open(QString::fromStdString(path)), "cannot open ", path, ": ", session.lastError().toStdString());
    REEF_CHECK(w.hasClustering(), "no clustering in ", path, ": ", w.lastError().toStdString());
    // The harness reads the state through its own connection, as the edit stream does.
    auto reader = Project::open(path, OpenMode::ReadWrite);
    auto line = [&](long step) {
      reef::testing::appendLine(fd, reef::testing::stateLine(*reader, w.curation()->clusteringId(), step));
    };
    std::mt19937 rng(static_cast<std::mt19937::result_type>(seed));
    auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
    line(0);
    for (long step = 1; step <= steps; ++step) {
      const int rows = w.clusterProxy()->rowCount();
      REEF_CHECK(rows > 0, "the clustering has no clusters");
      const int action = pick(7);
      QListView* tiles = w.clusterView();
      tiles->setFocus();
      if (action == 0 && rows >= 2) {  // merge two or three tiles
        std::vector<int> sel{pick(rows), pick(rows)};
        if (rows >= 3 && pick(2) == 0) sel.push_back(pick(rows));
        selectRows(w, sel);
        QTest::keyClick(tiles, Qt::Key_M);
      } else if (action == 1) {  // move one or two sequences of a tile into a new cluster
        selectRows(w, {pick(rows)});
        const int n = w.sequenceModel()->rowCount();
        if (n >= 2) {
          QItemSelection sel;
          const int first = pick(n);
          sel.select(w.sequenceModel()->index(first), w.sequenceModel()->index(first));
          w.sequenceView()->selectionModel()->select(sel, QItemSelectionModel::ClearAndSelect);
          w.sequenceView()->setFocus();
          QTest::keyClick(w.sequenceView(), Qt::Key_N);
        }
      } else if (action == 2) {  // assign a class by its digit (making the class first when needed)
        if (w.curation()->classes().size() < 3) {
          w.createClass(QStringLiteral("class%1").arg(step));
          line(step);
        }
        selectRows(w, {pick(rows)});
        const int k = 1 + pick(static_cast<int>(w.curation()->classes().size()));
        QTest::keyClick(tiles, static_cast<Qt::Key>(Qt::Key_0 + k));
      } else if (action == 3) {  // reviewed, go to the next
        selectRows(w, {pick(rows)});
        QTest::keyClick(tiles, Qt::Key_Return);
      } else if (action == 4) {  // discard / restore
        selectRows(w, {pick(rows)});
        QTest::keyClick(tiles, Qt::Key_J);
      } else if (action == 5) {
        QTest::keyClick(tiles, Qt::Key_Z, Qt::ControlModifier);
      } else {
        QTest::keyClick(tiles, Qt::Key_Z, Qt::ControlModifier | Qt::ShiftModifier);
      }
      line(step);
    }
    ::close(fd);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reef_gui_edit_stream: %s\n", e.what());
    return 1;
  }
  return 0;
}
