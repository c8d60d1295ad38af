lapnav_add_gtest(NAME LapNavProjectionTests
  SOURCES ProjectionTest.cxx
  LIBRARIES LapNavProjection LapNavCalibration
  LABELS unit)

# Off-screen rendering: needs an X display (label gui, run under xvfb-run).
lapnav_add_gtest(NAME LapNavProjectionRenderTests
  SOURCES OverlayRenderTest.cxx
  LIBRARIES LapNavProjection LapNavCalibration LapNavPictures LapNavReconstruction
    VTK::CommonCore VTK::CommonDataModel VTK::FiltersSources VTK::IOLegacy VTK::RenderingCore VTK::RenderingOpenGL2
    opencv_core opencv_imgproc opencv_calib3d
  LABELS gui)
vtk_module_autoinit(TARGETS LapNavProjectionRenderTests MODULES VTK::CommonCore VTK::CommonDataModel
  VTK::FiltersSources VTK::IOLegacy VTK::RenderingCore VTK::RenderingOpenGL2)
