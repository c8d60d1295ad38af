# The command line tested as a user runs it: the real binary, its exit codes and its output.
file(GLOB LAPNAV_CLI_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lapnav*Test.cxx)
lapnav_add_gtest(NAME LapNavCLITests SOURCES ${LAPNAV_CLI_TEST_SOURCES} lapnavTestRunner.cxx
  LIBRARIES LapNavMRML nlohmann_json::nlohmann_json LABELS unit)
target_compile_definitions(LapNavCLITests PRIVATE LAPNAV_EXECUTABLE="$<TARGET_FILE:lapnav>")
add_dependencies(LapNavCLITests lapnav)
target_include_directories(LapNavCLITests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing)
target_sources(LapNavCLITests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx)
