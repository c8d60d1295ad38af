lapnav_add_gtest(NAME LapNavSimulationTests
  SOURCES StudySimulationTest.cxx
  LIBRARIES LapNavSimulation LapNavRegistration
  LABELS unit)
