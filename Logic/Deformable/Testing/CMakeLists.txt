lapnav_add_gtest(NAME LapNavDeformableTests
  SOURCES FreeFormDeformationTest.cxx FoldPreventionTest.cxx
  LIBRARIES LapNavDeformable LapNavRegistration ${ITK_LIBRARIES} VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy
    VTK::IOGeometry
  LABELS unit)
# FoldPreventionTest reads the benchmark's kidney through the registration tests' helpers.
target_include_directories(LapNavDeformableTests PRIVATE ${PROJECT_SOURCE_DIR}/Logic/Registration/Testing)
vtk_module_autoinit(TARGETS LapNavDeformableTests MODULES VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy
  VTK::IOGeometry)
