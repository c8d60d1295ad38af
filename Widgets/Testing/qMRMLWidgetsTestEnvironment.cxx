#include "qMRMLWidgetsTestEnvironment.h"

#include <QApplication>
#include <QSurfaceFormat>
#include <QVTKOpenGLNativeWidget.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

namespace
{
int Argc = 1;
char Name[] = "LapNavWidgetTests";
char* Argv[] = { Name, nullptr };

class QtEnvironment : public ::testing::Environment
{
public:
  void SetUp() override
  {
    if (!qmrmltest::HasDisplay())
    {
      qputenv("QT_QPA_PLATFORM", "offscreen");
    }
    // VTK's OpenGL widget needs its surface format before the application exists.
    QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
    this->App = std::make_unique<QApplication>(Argc, Argv);
  }
  void TearDown() override { this->App.reset(); }

private:
  std::unique_ptr<QApplication> App;
};

// Registered before main runs: gtest_main then calls RUN_ALL_TESTS.
const auto* const Registered = ::testing::AddGlobalTestEnvironment(new QtEnvironment);
} // namespace

namespace qmrmltest
{
bool HasDisplay()
{
  const char* display = std::getenv("DISPLAY");
  return display && *display;
}

void ProcessEvents()
{
  for (int i = 0; i < 3; ++i)
  {
    QApplication::processEvents();
  }
}
} // namespace qmrmltest
