// lapnav-gui: the LapNav application (Qt). `lapnav-gui [scene.mrml]`, and
// `--module NAME --screenshot out.png` to render a panel for the documentation.
#include "qLapNavMainWindow.h"

#include <QApplication>
#include <QCommandLineParser>
#include <QSurfaceFormat>
#include <QTimer>
#include <QVTKOpenGLNativeWidget.h>

#include <cstdio>

int main(int argc, char** argv)
{
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  QApplication::setOrganizationName("LapNav");
  QApplication::setApplicationName("lapnav-gui");
  QApplication::setApplicationVersion(LAPNAV_VERSION);

  QCommandLineParser parser;
  parser.setApplicationDescription("LapNav: augmented-reality navigation for laparoscopic surgery");
  parser.addHelpOption();
  parser.addVersionOption();
  parser.addPositionalArgument("scene", "a scene file (.mrml or .mrb) to open");
  QCommandLineOption module("module", "the module panel to show", "name", "Data");
  QCommandLineOption screenshot("screenshot", "render the window into a PNG and quit", "file.png");
  parser.addOption(module);
  parser.addOption(screenshot);
  parser.process(app);

  qLapNavMainWindow window;
  const bool batch = parser.isSet(screenshot);
  if (batch)
  {
    window.setErrorReporter([](const QString& message) { std::fprintf(stderr, "lapnav-gui: error: %s\n", qPrintable(message)); });
  }
  if (!parser.positionalArguments().isEmpty() && !window.openScene(parser.positionalArguments().first()))
  {
    return 1;
  }
  if (!window.moduleNames().contains(parser.value(module)))
  {
    std::fprintf(stderr, "lapnav-gui: error: unknown module '%s' (modules: %s)\n", qPrintable(parser.value(module)),
      qPrintable(window.moduleNames().join(", ")));
    return 2;
  }
  window.selectModule(parser.value(module));
  window.show();
  if (batch)
  {
    int status = 1;
    QTimer::singleShot(500, &window, [&] {
      status = window.saveScreenshot(parser.value(screenshot)) ? 0 : 1;
      if (status != 0)
      {
        std::fprintf(stderr, "lapnav-gui: error: cannot write %s\n", qPrintable(parser.value(screenshot)));
      }
      app.exit(status);
    });
    app.exec();
    return status;
  }
  return app.exec();
}
