// reefsearch-studio: the desktop GUI. Wiring only: parses the command line and opens the window.
//   reefsearch-studio [PROJECT.reef] [--demo [--demo-dir DIR] [--rebuild-demo]] [--tab overview|workbench|search]
//                     [--screenshot OUT.png]

#include <QApplication>
#include <QCommandLineParser>
#include <QDir>
#include <QIcon>
#include <QStandardPaths>
#include <QTimer>

#include <cstdio>

#include "core/util/memory.h"
#include "ui/job_runner.h"
#include "ui/main_window.h"
#include "ui/preview_view.h"
#include "ui/search_panel.h"
#include "ui/search_tab.h"

int main(int argc, char** argv) {
  reef::keepFreedMemory();  // the preview's per-frame buffers (core/util/memory.h)
  QApplication app(argc, argv);
  Q_INIT_RESOURCE(resources);
  QApplication::setWindowIcon(QIcon(QStringLiteral(":/reefsearch/reefsearch.png")));
  QApplication::setOrganizationName(QStringLiteral("ReefSearch"));
  QApplication::setApplicationName(QStringLiteral("ReefSearch Studio"));
  QApplication::setApplicationVersion(QStringLiteral("0.1.0"));

  QCommandLineParser parser;
  parser.setApplicationDescription(QStringLiteral("ReefSearch Studio: weak supervision and visual search for reef video"));
  parser.addHelpOption();
  parser.addVersionOption();
  parser.addPositionalArgument(QStringLiteral("project"), QStringLiteral("project file to open (*.reef)"));
  QCommandLineOption demo(QStringLiteral("demo"), QStringLiteral("build (or reuse) the demo project and open it"));
  QCommandLineOption demoDir(QStringLiteral("demo-dir"), QStringLiteral("folder of the demo project"), QStringLiteral("DIR"),
                             QStandardPaths::writableLocation(QStandardPaths::AppDataLocation) + QStringLiteral("/demo"));
  QCommandLineOption rebuild(QStringLiteral("rebuild-demo"), QStringLiteral("rebuild the demo even if it exists"));
  QCommandLineOption shot(QStringLiteral("screenshot"),
                          QStringLiteral("save a screenshot of the window once the project is open, then quit"),
                          QStringLiteral("PNG"));
  QCommandLineOption tab(QStringLiteral("tab"),
                         QStringLiteral("the tab to show once the project is open: overview, workbench or search (with "
                                        "--demo and an empty search, a brain-coral sequence is pre-picked as exemplar)"),
                         QStringLiteral("NAME"));
  parser.addOptions({demo, demoDir, rebuild, shot, tab});
  parser.process(app);
  const QString tabName = parser.value(tab);
  if (parser.isSet(tab) && tabName != QLatin1String("overview") && tabName != QLatin1String("workbench") &&
      tabName != QLatin1String("search")) {
    fprintf(stderr, "reefsearch-studio: --tab must be overview, workbench or search (got '%s')\n", qPrintable(tabName));
    return 2;
  }

  reef::ui::MainWindow window;
  window.show();
  if (parser.isSet(tab)) {
    const bool isDemo = parser.isSet(demo);
    const QString labels = parser.value(demoDir) + QStringLiteral("/demo.labels.csv");
    QObject::connect(&window, &reef::ui::MainWindow::projectOpened, &window, [&window, tabName, isDemo, labels] {
      if (tabName == QLatin1String("overview")) window.showWorkbench(false);
      else if (tabName == QLatin1String("workbench")) window.showWorkbench(true);
      else {
        window.showSearch();
        reef::ui::SearchPanel* panel = window.searchTab()->panel();
        if (isDemo && panel->model()->rowCount() == 0 && panel->addExemplarOfClass(labels, QStringLiteral("brain_coral"))) {
          // (The new search compares against the frame's mean, so the default 0-1 scale has contrast.)
          window.searchTab()->preview()->showFrame(panel->model()->exemplars().front().frameIndex);
        }
      }
    });
  }

  if (parser.isSet(shot)) {
    const QString out = parser.value(shot);
    // On the search tab, waits (up to 30 s) for the preview's first answer before the picture.
    auto take = [&window, out] {
      auto* poll = new QTimer(&window);
      auto* waited = new int(0);
      QObject::connect(poll, &QTimer::timeout, &window, [&window, out, poll, waited] {
        reef::ui::PreviewPanel* preview = window.searchTab()->preview();
        const bool searching = window.searchTab()->isVisible() && !preview->source().path.isEmpty();
        if (searching && !(preview->resultsReceived() > 0 && preview->idle()) && ++*waited < 300) return;
        poll->stop();
        delete waited;
        QTimer::singleShot(200, &window, [&window, out] {
          window.grab().save(out);
          QApplication::quit();
        });
      });
      poll->start(100);
    };
    QObject::connect(&window, &reef::ui::MainWindow::projectOpened, &window, take);
    QObject::connect(window.jobRunner(), &reef::ui::JobRunner::finished, &window,
                     [take](bool ok, bool, const QString&) {
                       if (!ok) take();
                     });
    if (!parser.isSet(demo) && parser.positionalArguments().isEmpty()) take();
  }

  if (parser.isSet(demo)) {
    QDir().mkpath(parser.value(demoDir));
    window.buildDemo(parser.value(demoDir), parser.isSet(rebuild));
  } else if (!parser.positionalArguments().isEmpty()) {
    window.openProject(parser.positionalArguments().first());
  }
  return app.exec();
}
