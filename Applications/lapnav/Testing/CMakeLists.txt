# The command line tested as a user runs it: the real binary, its exit codes and its output.
lapnav_add_gtest(NAME LapNavCLITests SOURCES lapnavCLITest.cxx lapnavRegisterTest.cxx lapnavTestRunner.cxx LIBRARIES LapNavMRML nlohmann_json::nlohmann_json
  LABELS unit)
target_compile_definitions(LapNavCLITests PRIVATE LAPNAV_EXECUTABLE="$<TARGET_FILE:lapnav>")
add_dependencies(LapNavCLITests lapnav)
target_include_directories(LapNavCLITests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing)
target_sources(LapNavCLITests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx)
