# Segmentation module logic: CT volumes and seeds in; segmentation, label map,
# model, markups and point-cloud nodes out, with progress events.
file(GLOB LAPNAV_SEGMENTATION_MODULE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/Logic/*.cxx)
add_library(LapNavSegmentationModuleLogic STATIC ${LAPNAV_SEGMENTATION_MODULE_SOURCES})
target_include_directories(LapNavSegmentationModuleLogic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/Logic)
target_link_libraries(LapNavSegmentationModuleLogic PUBLIC LapNavMRML LapNavSegmentation LapNavPictures
  PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::FiltersSources VTK::RenderingCore)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
if(LAPNAV_BUILD_BENCHMARKS)
  add_subdirectory(${PROJECT_SOURCE_DIR}/Logic/Segmentation/Benchmarks ${CMAKE_CURRENT_BINARY_DIR}/Benchmarks)
endif()
