lapnav_add_gtest(NAME LapNavRegistrationModuleTests
  SOURCES vtkSlicerRegistrationLogicTest.cxx ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx
  LIBRARIES LapNavRegistrationModuleLogic
  LABELS unit)
target_include_directories(LapNavRegistrationModuleTests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing)
