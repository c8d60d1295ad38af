# The Segmentation module's Qt panel (widgets layer).
set(CMAKE_AUTOMOC ON)
file(GLOB LAPNAV_SEGMENTATION_WIDGET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/q*.cxx)
add_library(LapNavSegmentationModuleWidgets STATIC ${LAPNAV_SEGMENTATION_WIDGET_SOURCES})
target_include_directories(LapNavSegmentationModuleWidgets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavSegmentationModuleWidgets PUBLIC LapNavWidgets LapNavSegmentationModuleLogic Qt5::Widgets
  PRIVATE VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::RenderingCore)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
