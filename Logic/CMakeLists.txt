# Algorithms layer: one library per area, no MRML, no Qt. Metrics first:
# other areas report with it.
foreach(area Pictures Metrics Registration Deformable Segmentation Tracking Simulation Calibration Reconstruction Projection)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
