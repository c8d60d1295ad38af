file(GLOB LAPNAV_RECONSTRUCTION_MODULE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*Test.cxx)
# Synthetic pairs are ray-cast on the CPU (PlaneStereo.h): no display needed.
lapnav_add_gtest(NAME LapNavReconstructionModuleTests
  SOURCES ${LAPNAV_RECONSTRUCTION_MODULE_TESTS}
  LIBRARIES LapNavReconstructionModuleLogic VTK::CommonCore VTK::CommonDataModel
  LABELS unit)
target_include_directories(LapNavReconstructionModuleTests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
