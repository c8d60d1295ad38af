# Cross-module regression tests on saved scenes (ctest label `regression`).
if(BUILD_TESTING AND TARGET lapnav)
  add_subdirectory(Regression)
endif()
