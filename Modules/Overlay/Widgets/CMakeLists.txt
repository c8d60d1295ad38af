# The Overlay module's Qt view (widgets layer): the AR view.
set(CMAKE_AUTOMOC ON)
file(GLOB LAPNAV_OVERLAY_WIDGET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/q*.cxx)
add_library(LapNavOverlayModuleWidgets STATIC ${LAPNAV_OVERLAY_WIDGET_SOURCES})
target_include_directories(LapNavOverlayModuleWidgets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavOverlayModuleWidgets PUBLIC LapNavWidgets LapNavOverlayModuleLogic Qt5::Widgets
  PRIVATE VTK::CommonCore VTK::CommonMath)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
