# Loadable modules: each module's logic (no Qt), as Slicer's Modules/Loadable.
foreach(module Segmentation Registration Tracking Calibration Overlay Reconstruction)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
