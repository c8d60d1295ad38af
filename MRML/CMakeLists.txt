# The scene library: nodes, storage nodes and the scene (MRML layer).
# Sources are globbed so that node classes can be added without editing this file.
file(GLOB LAPNAV_MRML_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cxx)
find_package(EXPAT REQUIRED)

set(LAPNAV_MRML_LINK
  ${VTK_LIBRARIES} ${ITK_LIBRARIES} EXPAT::EXPAT PkgConfig::LIBZIP Eigen3::Eigen nlohmann_json::nlohmann_json)

add_library(LapNavMRML STATIC ${LAPNAV_MRML_SOURCES})
target_include_directories(LapNavMRML PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavMRML PUBLIC ${LAPNAV_MRML_LINK})
target_include_directories(LapNavMRML SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
vtk_module_autoinit(TARGETS LapNavMRML MODULES ${VTK_LIBRARIES})

# A copy built with AddressSanitizer and UBSan for the loader fuzz test.
if(LAPNAV_FUZZ_ASAN AND NOT LAPNAV_SANITIZE)
  add_library(LapNavMRML_asan STATIC ${LAPNAV_MRML_SOURCES})
  target_include_directories(LapNavMRML_asan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(LapNavMRML_asan SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
  target_link_libraries(LapNavMRML_asan PUBLIC ${LAPNAV_MRML_LINK})
  target_compile_options(LapNavMRML_asan PRIVATE ${LAPNAV_SANITIZER_FLAGS} -O1)
  target_link_options(LapNavMRML_asan PUBLIC ${LAPNAV_SANITIZER_FLAGS})
endif()

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
