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

# A module's Qt panels (widgets layer): every q*.cxx of the calling folder in
# library NAME, linked to the widgets and the module's logic, and its panel
# tests in Testing/ when testing is on.
#   lapnav_add_module_widgets(NAME <lib> LOGIC <module logic lib> [PRIVATE_LIBRARIES ...])
function(lapnav_add_module_widgets)
  cmake_parse_arguments(ARG "" "NAME;LOGIC" "PRIVATE_LIBRARIES" ${ARGN})
  set(CMAKE_AUTOMOC ON)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/q*.cxx)
  add_library(${ARG_NAME} STATIC ${sources})
  target_include_directories(${ARG_NAME} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${ARG_NAME} PUBLIC LapNavWidgets ${ARG_LOGIC} Qt5::Widgets PRIVATE ${ARG_PRIVATE_LIBRARIES})
  if(BUILD_TESTING)
    add_subdirectory(Testing)
  endif()
endfunction()

# One QTest-under-GoogleTest binary (label gui) per *Test.cxx of the calling
# folder, each with the widget and scene test helpers.
#   lapnav_add_panel_tests(LIBRARIES <panel lib> ...)
function(lapnav_add_panel_tests)
  cmake_parse_arguments(ARG "" "" "LIBRARIES" ${ARGN})
  set(CMAKE_AUTOMOC ON)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
  foreach(test_source ${tests})
    get_filename_component(test_name ${test_source} NAME_WE)
    lapnav_add_gtest(NAME ${test_name}
      SOURCES ${test_source} ${PROJECT_SOURCE_DIR}/Widgets/Testing/qMRMLWidgetsTestEnvironment.cxx
        ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx
      LIBRARIES ${ARG_LIBRARIES} Qt5::Test VTK::GUISupportQt
      LABELS gui)
    target_include_directories(${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/Widgets/Testing
      ${PROJECT_SOURCE_DIR}/MRML/Testing)
    vtk_module_autoinit(TARGETS ${test_name} MODULES VTK::GUISupportQt VTK::RenderingOpenGL2
      VTK::InteractionStyle VTK::RenderingFreeType)
  endforeach()
endfunction()
