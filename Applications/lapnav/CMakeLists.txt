# The `lapnav` command line (no Qt): one source file per command area.
add_executable(lapnav
  lapnav.cxx
  lapnavCLI.cxx
  lapnavSceneIO.cxx
  lapnavSceneCommands.cxx
  lapnavDemoCommands.cxx
  lapnavRegisterCommands.cxx)
target_compile_definitions(lapnav PRIVATE LAPNAV_VERSION="${PROJECT_VERSION}"
  LAPNAV_DEFAULT_DATA_DIR="${LAPNAV_SHARED_DATA_DIR}")
target_link_libraries(lapnav PRIVATE LapNavMRML LapNavRegistrationModuleLogic nlohmann_json::nlohmann_json)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
