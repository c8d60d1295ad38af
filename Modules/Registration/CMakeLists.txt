# Registration module logic: registers scene nodes with Logic/Registration and
# writes the result into linear transform nodes, with undo.
add_library(LapNavRegistrationModuleLogic STATIC Logic/vtkSlicerRegistrationLogic.cxx)
target_include_directories(LapNavRegistrationModuleLogic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/Logic)
target_link_libraries(LapNavRegistrationModuleLogic PUBLIC LapNavMRML LapNavRegistration)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
