lapnav_add_gtest(NAME LapNavReconstructionTests
  SOURCES StereoReconstructionTest.cxx
  LIBRARIES LapNavReconstruction LapNavCalibration
  LABELS unit)

# Rendered ground truth: needs an X display (label gui, run under xvfb-run).
lapnav_add_gtest(NAME LapNavReconstructionRenderTests
  SOURCES SyntheticStereoTest.cxx SyntheticStereo.cxx
  LIBRARIES LapNavReconstruction LapNavProjection LapNavPictures LapNavRegistration LapNavMetrics
    VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::RenderingCore VTK::RenderingOpenGL2
  LABELS gui)
target_include_directories(LapNavReconstructionRenderTests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
vtk_module_autoinit(TARGETS LapNavReconstructionRenderTests MODULES VTK::CommonCore VTK::CommonDataModel
  VTK::IOLegacy VTK::RenderingCore VTK::RenderingOpenGL2)
