# One QTest-under-GoogleTest binary per view test (label gui).
set(CMAKE_AUTOMOC ON)
file(GLOB LAPNAV_OVERLAY_WIDGET_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
foreach(test_source ${LAPNAV_OVERLAY_WIDGET_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  lapnav_add_gtest(NAME ${test_name}
    SOURCES ${test_source} ${PROJECT_SOURCE_DIR}/Widgets/Testing/qMRMLWidgetsTestEnvironment.cxx
      ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx
    LIBRARIES LapNavOverlayModuleWidgets LapNavPictures Qt5::Test VTK::GUISupportQt VTK::FiltersSources
    LABELS gui)
  target_include_directories(${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/Widgets/Testing ${PROJECT_SOURCE_DIR}/MRML/Testing)
  vtk_module_autoinit(TARGETS ${test_name} MODULES VTK::GUISupportQt VTK::RenderingOpenGL2
    VTK::InteractionStyle VTK::RenderingFreeType)
endforeach()
