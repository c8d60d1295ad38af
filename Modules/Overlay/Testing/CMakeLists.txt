file(GLOB LAPNAV_OVERLAY_MODULE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
# The overlay renders: label gui (xvfb-run).
lapnav_add_gtest(NAME LapNavOverlayModuleTests
  SOURCES ${LAPNAV_OVERLAY_MODULE_TESTS} ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx
  LIBRARIES LapNavOverlayModuleLogic LapNavPictures VTK::FiltersSources VTK::RenderingOpenGL2
  LABELS gui)
target_include_directories(LapNavOverlayModuleTests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing)
vtk_module_autoinit(TARGETS LapNavOverlayModuleTests MODULES VTK::FiltersSources VTK::RenderingOpenGL2)
