# The study simulator of the two-step OR workflow, a simulated tracked
# pointer, the paths its samples take to the workflow (in process or
# OpenIGTLink on loopback) and the report's pictures (algorithms layer: no MRML).
add_library(LapNavSimulation STATIC
  ReportPictures.cxx
  SamplePlayer.cxx
  SimulatedToolSource.cxx
  StudySimulation.cxx)
target_include_directories(LapNavSimulation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  # TrackedToolSource.h is an interface: the simulated source needs only the header.
  ${PROJECT_SOURCE_DIR}/Logic/Tracking)
target_link_libraries(LapNavSimulation
  PUBLIC LapNavRegistration Eigen3::Eigen
  # The post-resection push: lapnav::deformable's tool-like deformation.
  LapNavDeformable
  # The OpenIGTLink sample player: the OR's client and a loopback server.
  PRIVATE LapNavTracking LapNavPictures VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::FiltersSources
    VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::ChartsCore VTK::ViewsContext2D
    VTK::RenderingContext2D VTK::RenderingContextOpenGL2)
vtk_module_autoinit(TARGETS LapNavSimulation MODULES VTK::RenderingOpenGL2 VTK::RenderingFreeType
  VTK::RenderingContextOpenGL2 VTK::ChartsCore VTK::ViewsContext2D VTK::RenderingContext2D)

if(BUILD_TESTING)
  add_subdirectory(Testing)
endif()
