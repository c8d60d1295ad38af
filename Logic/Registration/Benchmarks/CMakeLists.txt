# bench_icp: our ICP side by side with VTK's vtkIterativeClosestPointTransform
# and, when CMake finds it, Open3D's point-to-plane RegistrationICP (Debian's
# libopen3d-dev: an optional anchor of this benchmark only, never of the product).
find_package(Open3D QUIET)

set(_bench_sources bench_icp.cxx)
if(Open3D_FOUND)
  list(APPEND _bench_sources Open3DAnchor.cxx)
  message(STATUS "bench_icp: Open3D ${Open3D_VERSION} found, used as an anchor")
else()
  list(APPEND _bench_sources Open3DAnchorMissing.cxx)
  message(STATUS "bench_icp: Open3D not found, its anchor is skipped")
endif()

add_executable(bench_icp ${_bench_sources})
target_include_directories(bench_icp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../Testing)
target_compile_definitions(bench_icp PRIVATE LAPNAV_SHARED_DATA_DIR="${LAPNAV_SHARED_DATA_DIR}")
target_link_libraries(bench_icp PRIVATE LapNavRegistration
  VTK::CommonCore VTK::CommonDataModel VTK::CommonTransforms VTK::FiltersGeneral VTK::IOLegacy VTK::IOGeometry)
if(Open3D_FOUND)
  # OpenMP only to choose Open3D's thread count (it is built with OpenMP).
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  target_link_libraries(bench_icp PRIVATE Open3D::Open3D OpenMP::OpenMP_CXX)
endif()
vtk_module_autoinit(TARGETS bench_icp MODULES VTK::CommonCore VTK::CommonDataModel VTK::CommonTransforms
  VTK::FiltersGeneral VTK::IOLegacy VTK::IOGeometry)

add_test(NAME bench_icp COMMAND bench_icp)
set_tests_properties(bench_icp PROPERTIES LABELS bench TIMEOUT 1800)
