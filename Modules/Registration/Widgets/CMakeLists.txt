# The Registration module's Qt panels (widgets layer).
set(CMAKE_AUTOMOC ON)
add_library(LapNavRegistrationModuleWidgets STATIC qSlicerRegistrationModuleWidget.cxx)
target_include_directories(LapNavRegistrationModuleWidgets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavRegistrationModuleWidgets PUBLIC LapNavWidgets LapNavRegistrationModuleLogic Qt5::Widgets)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
