file(GLOB LAPNAV_REGISTRATION_MODULE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
lapnav_add_gtest(NAME LapNavRegistrationModuleTests
  SOURCES ${LAPNAV_REGISTRATION_MODULE_TESTS} ${PROJECT_SOURCE_DIR}/MRML/Testing/MRMLTestUtilities.cxx
  LIBRARIES LapNavRegistrationModuleLogic
  LABELS unit)
target_include_directories(LapNavRegistrationModuleTests PRIVATE ${PROJECT_SOURCE_DIR}/MRML/Testing
  ${PROJECT_SOURCE_DIR}/Logic/Registration/Testing)
