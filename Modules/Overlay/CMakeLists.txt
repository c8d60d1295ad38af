# Overlay module logic: scene nodes (models, point clouds, markups,
# transforms) drawn over a laparoscope frame or video through the camera
# model; the algorithms are in Logic/Projection.
file(GLOB LAPNAV_OVERLAY_MODULE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/Logic/*.cxx)
add_library(LapNavOverlayModuleLogic STATIC ${LAPNAV_OVERLAY_MODULE_SOURCES})
target_include_directories(LapNavOverlayModuleLogic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/Logic)
target_link_libraries(LapNavOverlayModuleLogic
  PUBLIC LapNavMRML LapNavProjection LapNavReconstruction LapNavCalibration
  PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::CommonTransforms VTK::FiltersGeneral)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
