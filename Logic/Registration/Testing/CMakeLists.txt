lapnav_add_gtest(NAME LapNavRegistrationTests
  SOURCES
    PairedPointRegistrationTest.cxx
    IterativeClosestPointTest.cxx
    HiddenSurfaceRemovalTest.cxx
  LIBRARIES LapNavRegistration VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::IOGeometry)
target_include_directories(LapNavRegistrationTests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
vtk_module_autoinit(TARGETS LapNavRegistrationTests MODULES VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::IOGeometry)
