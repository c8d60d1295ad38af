# Deformable registration (algorithms layer: Eigen, the rigid registration's
# closest-point locators; ITK only inside .cxx files; no MRML).
add_library(LapNavDeformable STATIC
  DeformationSimulation.cxx
  FreeFormDeformation.cxx)
target_include_directories(LapNavDeformable PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavDeformable PUBLIC Eigen3::Eigen LapNavRegistration)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
if(LAPNAV_BUILD_BENCHMARKS)
  add_subdirectory(Benchmarks)
endif()
