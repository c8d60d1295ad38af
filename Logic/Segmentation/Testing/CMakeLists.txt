file(GLOB LAPNAV_SEGMENTATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
lapnav_add_gtest(NAME LapNavSegmentationTests
  SOURCES ${LAPNAV_SEGMENTATION_TESTS}
  LIBRARIES LapNavSegmentation LapNavRegistration VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::FiltersCore)
target_include_directories(LapNavSegmentationTests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
vtk_module_autoinit(TARGETS LapNavSegmentationTests MODULES VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::FiltersCore)
