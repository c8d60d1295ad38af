lapnav_add_gtest(NAME LapNavSimulationTests
  SOURCES StudySimulationTest.cxx
  LIBRARIES LapNavSimulation LapNavRegistration VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::IOGeometry
  LABELS unit)
target_include_directories(LapNavSimulationTests PRIVATE ${PROJECT_SOURCE_DIR}/Logic/Registration/Testing)
