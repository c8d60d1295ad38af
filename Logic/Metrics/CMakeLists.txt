# Metrics and statistics (algorithms layer: Eigen only).
add_library(LapNavMetrics STATIC Statistics.cxx RegistrationErrors.cxx)
target_include_directories(LapNavMetrics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavMetrics PUBLIC Eigen3::Eigen)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
