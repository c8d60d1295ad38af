# Unit tests of the scene library, one file per area.
file(GLOB LAPNAV_MRML_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
lapnav_add_gtest(NAME LapNavMRMLTests SOURCES ${LAPNAV_MRML_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/MRMLTestUtilities.cxx
  LIBRARIES LapNavMRML)
target_include_directories(LapNavMRMLTests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_subdirectory(Fuzz)
