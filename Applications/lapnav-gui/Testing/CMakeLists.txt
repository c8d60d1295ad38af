set(CMAKE_AUTOMOC ON)
lapnav_add_gtest(NAME LapNavGuiTests
  SOURCES qLapNavMainWindowTest.cxx ${PROJECT_SOURCE_DIR}/Widgets/Testing/qMRMLWidgetsTestEnvironment.cxx
    ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx
  LIBRARIES LapNavGuiApp Qt5::Test VTK::GUISupportQt VTK::FiltersSources
  LABELS gui)
target_include_directories(LapNavGuiTests PRIVATE ${PROJECT_SOURCE_DIR}/Widgets/Testing ${PROJECT_SOURCE_DIR}/MRML/Testing)
vtk_module_autoinit(TARGETS LapNavGuiTests MODULES VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::InteractionStyle
  VTK::RenderingFreeType)
