# The overlay algorithms (the issue's "Logic/Overlay"; this area is called
# Projection in the layer table): VTK off-screen rendering through an OpenCV
# camera model, visibility of targets, projected error. No MRML.
add_library(LapNavProjection STATIC
  CameraRendering.cxx
  Overlay.cxx
  ProjectedError.cxx)
target_include_directories(LapNavProjection PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavProjection
  PUBLIC Eigen3::Eigen LapNavCalibration LapNavReconstruction VTK::CommonCore VTK::CommonDataModel
  PRIVATE LapNavPictures LapNavRegistration LapNavMetrics
    VTK::CommonMath VTK::CommonTransforms VTK::FiltersGeneral VTK::FiltersCore VTK::RenderingCore
    VTK::RenderingOpenGL2 VTK::InteractionStyle
    opencv_core opencv_imgproc opencv_videoio)
vtk_module_autoinit(TARGETS LapNavProjection MODULES VTK::RenderingOpenGL2 VTK::InteractionStyle)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
