# Rigid registration algorithms (algorithms layer: VTK, Eigen, nanoflann; no MRML).
find_path(LAPNAV_NANOFLANN_INCLUDE_DIR nanoflann.hpp)
if(NOT LAPNAV_NANOFLANN_INCLUDE_DIR)
  message(FATAL_ERROR "nanoflann.hpp not found: install Debian's libnanoflann-dev (scripts/bootstrap does)")
endif()

add_library(LapNavRegistration STATIC
  ClosestPointLocators.cxx
  FiducialErrors.cxx
  HiddenSurfaceRemoval.cxx
  IterativeClosestPoint.cxx
  PairedPointRegistration.cxx
  RegistrationTypes.cxx
  RegistrationVtk.cxx)
target_include_directories(LapNavRegistration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(LapNavRegistration SYSTEM PRIVATE ${LAPNAV_NANOFLANN_INCLUDE_DIR})
target_link_libraries(LapNavRegistration
  PUBLIC Eigen3::Eigen
  PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::CommonMath Threads::Threads)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
if(LAPNAV_BUILD_BENCHMARKS)
  add_subdirectory(Benchmarks)
endif()
