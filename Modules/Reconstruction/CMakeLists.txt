# Reconstruction module logic: tracked stereo pairs reconstructed, placed in
# tracker coordinates, composited and filtered into a point-cloud node; the
# algorithms are in Logic/Reconstruction.
file(GLOB LAPNAV_RECONSTRUCTION_MODULE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/Logic/*.cxx)
add_library(LapNavReconstructionModuleLogic STATIC ${LAPNAV_RECONSTRUCTION_MODULE_SOURCES})
target_include_directories(LapNavReconstructionModuleLogic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/Logic)
target_link_libraries(LapNavReconstructionModuleLogic
  PUBLIC LapNavMRML LapNavReconstruction LapNavCalibration
  PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::CommonMath)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
