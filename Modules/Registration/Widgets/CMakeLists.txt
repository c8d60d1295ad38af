# The Registration module's Qt panels (widgets layer).
set(CMAKE_AUTOMOC ON)
file(GLOB LAPNAV_REGISTRATION_WIDGET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/q*.cxx)
add_library(LapNavRegistrationModuleWidgets STATIC ${LAPNAV_REGISTRATION_WIDGET_SOURCES})
target_include_directories(LapNavRegistrationModuleWidgets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavRegistrationModuleWidgets PUBLIC LapNavWidgets LapNavRegistrationModuleLogic Qt5::Widgets
  PRIVATE VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::RenderingCore)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
