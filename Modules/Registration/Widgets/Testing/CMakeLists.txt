set(CMAKE_AUTOMOC ON)
lapnav_add_gtest(NAME LapNavRegistrationWidgetsTests
  SOURCES qSlicerRegistrationModuleWidgetTest.cxx ${PROJECT_SOURCE_DIR}/Widgets/Testing/qMRMLWidgetsTestEnvironment.cxx
  LIBRARIES LapNavRegistrationModuleWidgets Qt5::Test VTK::GUISupportQt
  LABELS gui)
target_include_directories(LapNavRegistrationWidgetsTests PRIVATE ${PROJECT_SOURCE_DIR}/Widgets/Testing)
vtk_module_autoinit(TARGETS LapNavRegistrationWidgetsTests MODULES VTK::GUISupportQt VTK::RenderingOpenGL2
  VTK::InteractionStyle VTK::RenderingFreeType)
