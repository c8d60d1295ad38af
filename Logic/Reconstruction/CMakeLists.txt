# Stereo surface reconstruction (algorithms layer: OpenCV in .cxx files only,
# Eigen; the camera model of LapNavCalibration; no MRML).
add_library(LapNavReconstruction STATIC
  ImageIO.cxx
  PointCloudFilters.cxx
  StereoReconstruction.cxx)
target_include_directories(LapNavReconstruction PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavReconstruction
  PUBLIC Eigen3::Eigen LapNavCalibration LapNavRegistration
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
if(LAPNAV_BUILD_BENCHMARKS)
  add_subdirectory(Benchmarks)
endif()
