# Off-screen pictures (VTK rendering to PNG) for reports and documentation.
find_package(X11 REQUIRED)
add_library(LapNavPictures STATIC OffScreenPicture.cxx)
target_include_directories(LapNavPictures PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavPictures
  PUBLIC VTK::CommonCore VTK::RenderingCore
  PRIVATE VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::InteractionStyle VTK::IOImage VTK::ImagingCore X11::X11)
vtk_module_autoinit(TARGETS LapNavPictures MODULES VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::InteractionStyle)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
