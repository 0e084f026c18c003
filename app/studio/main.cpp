// reefsearch-studio: the desktop GUI. Wiring only: parses the command line and opens the window.
//   reefsearch-studio [PROJECT.reef] [--demo [--demo-dir DIR] [--rebuild-demo]] [--screenshot OUT.png]

#include <QApplication>
#include <QCommandLineParser>
#include <QDir>
#include <QIcon>
#include <QStandardPaths>
#include <QTimer>

#include "ui/job_runner.h"
#include "ui/main_window.h"

int main(int argc, char** argv) {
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
  parser.addOptions({demo, demoDir, rebuild, shot});
  parser.process(app);

  reef::ui::MainWindow window;
  window.show();

  if (parser.isSet(shot)) {
    const QString out = parser.value(shot);
    auto take = [&window, out] {
      QTimer::singleShot(400, &window, [&window, out] {
        window.grab().save(out);
        QApplication::quit();
      });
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
