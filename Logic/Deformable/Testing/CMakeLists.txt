lapnav_add_gtest(NAME LapNavDeformableTests
  SOURCES FreeFormDeformationTest.cxx
  LIBRARIES LapNavDeformable ${ITK_LIBRARIES}
  LABELS unit)
