# lapnav-gui: the Qt application (all layers).
set(CMAKE_AUTOMOC ON)
add_library(LapNavGuiApp STATIC qLapNavMainWindow.cxx)
target_include_directories(LapNavGuiApp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavGuiApp PUBLIC LapNavWidgets LapNavRegistrationModuleWidgets LapNavSegmentationModuleWidgets
  LapNavOverlayModuleWidgets LapNavMRML Qt5::Widgets
  PRIVATE VTK::GUISupportQt)
add_executable(lapnav-gui main.cxx)
target_compile_definitions(lapnav-gui PRIVATE LAPNAV_VERSION="${PROJECT_VERSION}")
target_link_libraries(lapnav-gui PRIVATE LapNavGuiApp VTK::GUISupportQt)
vtk_module_autoinit(TARGETS lapnav-gui MODULES VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::InteractionStyle
  VTK::RenderingFreeType)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
