lapnav_add_gtest(NAME LapNavCalibrationTests
  SOURCES
    PivotCalibrationTest.cxx
    CameraModelTest.cxx
    CameraCalibrationTest.cxx
    HandEyeCalibrationTest.cxx
  LIBRARIES LapNavCalibration opencv_core opencv_imgproc opencv_imgcodecs
  LABELS unit)
target_include_directories(LapNavCalibrationTests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
