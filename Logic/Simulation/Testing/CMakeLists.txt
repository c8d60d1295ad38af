lapnav_add_gtest(NAME LapNavSimulationTests
  SOURCES StudySimulationTest.cxx
  LIBRARIES LapNavSimulation LapNavRegistration VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::IOGeometry
  LABELS unit)
target_include_directories(LapNavSimulationTests PRIVATE ${PROJECT_SOURCE_DIR}/Logic/Registration/Testing)

# OpenIGTLink on loopback only (127.0.0.1, an ephemeral port).
lapnav_add_gtest(NAME LapNavSamplePlayerTests
  SOURCES SamplePlayerTest.cxx
  LIBRARIES LapNavSimulation LapNavTracking
  LABELS unit)
target_include_directories(LapNavSamplePlayerTests PRIVATE ${PROJECT_SOURCE_DIR}/Logic/Tracking)
