set(CMAKE_AUTOMOC ON)
lapnav_add_gtest(NAME LapNavWidgetsTests
  SOURCES qMRMLWidgetsTest.cxx qMRMLSliceViewTest.cxx qMRMLWidgetsTestEnvironment.cxx
  LIBRARIES LapNavWidgets Qt5::Test VTK::GUISupportQt VTK::FiltersSources VTK::RenderingCore
  LABELS gui)
vtk_module_autoinit(TARGETS LapNavWidgetsTests MODULES VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::InteractionStyle
  VTK::RenderingFreeType)
