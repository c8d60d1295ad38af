include(CTest)
include(GoogleTest)

# lapnav_add_gtest(NAME name SOURCES ... LIBRARIES ... [LABELS unit])
# Every test binary is discovered test by test so ctest can filter and label them.
function(lapnav_add_gtest)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBRARIES;LABELS" ${ARGN})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBRARIES} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE
    LAPNAV_SHARED_DATA_DIR="${LAPNAV_SHARED_DATA_DIR}"
    LAPNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(_env "")
  if(LAPNAV_SANITIZE)
    set(_env ENVIRONMENT "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/Testing/lsan.supp")
  endif()
  gtest_discover_tests(${T_NAME} PROPERTIES LABELS "${T_LABELS}" ${_env} DISCOVERY_TIMEOUT 60)
endfunction()

# The shared data sets live beside the project, never inside it.
get_filename_component(_lapnav_shared "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(LAPNAV_SHARED_DATA_DIR "${_lapnav_shared}" CACHE PATH "Folder of the shared public data sets (../shared/data)")
