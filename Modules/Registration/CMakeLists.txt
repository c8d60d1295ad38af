# Registration module logic: rigid (paired-point, ICP) and deformable (FFD)
# registration of scene nodes, and the two-step OR workflow, with undo.
file(GLOB LAPNAV_REGISTRATION_MODULE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/Logic/*.cxx)
add_library(LapNavRegistrationModuleLogic STATIC ${LAPNAV_REGISTRATION_MODULE_SOURCES})
target_include_directories(LapNavRegistrationModuleLogic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/Logic)
target_link_libraries(LapNavRegistrationModuleLogic PUBLIC LapNavMRML LapNavRegistration)
# Optional areas the module uses once they exist.
foreach(lib LapNavMetrics LapNavDeformable LapNavTracking LapNavSimulation LapNavPictures)
  if(TARGET ${lib})
    target_link_libraries(LapNavRegistrationModuleLogic PUBLIC ${lib})
  endif()
endforeach()

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
# Its Qt panels come after the widgets library (Widgets/ is added after Modules/).
