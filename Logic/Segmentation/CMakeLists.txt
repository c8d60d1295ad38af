# Segmentation algorithms (algorithms layer: ITK, VTK, Eigen; no MRML): CT
# segmentation from seeds, label maps to closed surfaces, study targets.
file(GLOB LAPNAV_SEGMENTATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cxx)
add_library(LapNavSegmentation STATIC ${LAPNAV_SEGMENTATION_SOURCES})
target_include_directories(LapNavSegmentation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(LapNavSegmentation SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
target_link_libraries(LapNavSegmentation
  PUBLIC LapNavRegistration LapNavMetrics Eigen3::Eigen
  PRIVATE ${ITK_LIBRARIES}
    VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel VTK::FiltersCore VTK::FiltersGeneral
    VTK::FiltersModeling VTK::ImagingCore VTK::ImagingGeneral Threads::Threads)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
# Benchmarks/ times the whole workstation pipeline, scene loading included: it
# is added by Modules/Segmentation, once the module logic exists.
