# Qt widgets observing the scene (widgets layer: scene, Qt 5, VTK GUISupportQt).
set(CMAKE_AUTOMOC ON)
file(GLOB LAPNAV_WIDGET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/q*.cxx)
add_library(LapNavWidgets STATIC ${LAPNAV_WIDGET_SOURCES})
target_include_directories(LapNavWidgets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LapNavWidgets
  PUBLIC LapNavMRML LapNavTracking Qt5::Widgets
  PRIVATE VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::RenderingCore VTK::FiltersSources VTK::FiltersGeneral
    VTK::FiltersCore VTK::InteractionStyle VTK::RenderingFreeType)
vtk_module_autoinit(TARGETS LapNavWidgets MODULES VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::InteractionStyle
  VTK::RenderingFreeType)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()

# The modules' panels, which build on the widgets above.
foreach(module Segmentation Registration Overlay)
  if(EXISTS ${PROJECT_SOURCE_DIR}/Modules/${module}/Widgets/CMakeLists.txt)
    add_subdirectory(${PROJECT_SOURCE_DIR}/Modules/${module}/Widgets ${CMAKE_BINARY_DIR}/Modules/${module}/Widgets)
  endif()
endforeach()
