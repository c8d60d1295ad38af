# Calibration algorithms (algorithms layer: OpenCV and Eigen; no MRML): pivot,
# camera (chessboard, ChArUco), stereo, hand-eye, and the camera model every
# overlay projects through. OpenCV headers stay inside the .cxx files.
add_library(LapNavCalibration STATIC
  CalibrationFileUtilities.cxx
  CameraCalibration.cxx
  CameraModel.cxx
  HandEyeCalibration.cxx
  PivotCalibration.cxx)
target_include_directories(LapNavCalibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(LapNavCalibration SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(LapNavCalibration
  PUBLIC Eigen3::Eigen
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_aruco)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
