# The `lapnav` command line (no Qt): one lapnav<Area>Commands.cxx per command
# area, each registering its commands (LAPNAV_REGISTER_COMMANDS).
file(GLOB LAPNAV_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lapnav*Commands.cxx)
add_executable(lapnav
  lapnav.cxx
  lapnavCLI.cxx
  lapnavSceneIO.cxx
  ${LAPNAV_COMMAND_SOURCES})
target_compile_definitions(lapnav PRIVATE LAPNAV_VERSION="${PROJECT_VERSION}"
  LAPNAV_DEFAULT_DATA_DIR="${LAPNAV_SHARED_DATA_DIR}")
target_link_libraries(lapnav PRIVATE LapNavMRML nlohmann_json::nlohmann_json)
# Every module logic and algorithm library that exists is linked in.
foreach(lib LapNavRegistrationModuleLogic LapNavSegmentationModuleLogic LapNavTrackingModuleLogic
    LapNavCalibrationModuleLogic LapNavOverlayModuleLogic LapNavReconstructionModuleLogic LapNavMetrics LapNavDeformable LapNavSegmentation LapNavTracking
    LapNavCalibration LapNavReconstruction LapNavProjection LapNavPictures LapNavSimulation)
  if(TARGET ${lib})
    target_link_libraries(lapnav PRIVATE ${lib})
  endif()
endforeach()

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
