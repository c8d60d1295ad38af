file(GLOB LAPNAV_SEGMENTATION_MODULE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
lapnav_add_gtest(NAME LapNavSegmentationModuleTests
  SOURCES ${LAPNAV_SEGMENTATION_MODULE_TESTS} ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx
  LIBRARIES LapNavSegmentationModuleLogic VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore
  LABELS unit)
target_include_directories(LapNavSegmentationModuleTests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing)
vtk_module_autoinit(TARGETS LapNavSegmentationModuleTests MODULES VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore)
