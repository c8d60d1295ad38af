# bench_deformation: FFD against rigid ICP on the deformation benchmark, with
# ITK's own B-spline point-set registration as the anchor (ITK is a product
# dependency already; only this benchmark uses its optimisers here).
add_executable(bench_deformation bench_deformation.cxx)
target_include_directories(bench_deformation PRIVATE ${PROJECT_SOURCE_DIR}/Logic/Registration/Testing)
target_compile_definitions(bench_deformation PRIVATE LAPNAV_SHARED_DATA_DIR="${LAPNAV_SHARED_DATA_DIR}")
target_link_libraries(bench_deformation PRIVATE LapNavDeformable LapNavRegistration LapNavMetrics LapNavPictures
  ${ITK_LIBRARIES} VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy VTK::IOGeometry VTK::RenderingCore
  VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::RenderingAnnotation VTK::InteractionStyle)
vtk_module_autoinit(TARGETS bench_deformation MODULES VTK::CommonCore VTK::CommonDataModel VTK::IOLegacy
  VTK::IOGeometry VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::RenderingAnnotation
  VTK::InteractionStyle)

add_test(NAME bench_deformation COMMAND bench_deformation)
set_tests_properties(bench_deformation PROPERTIES LABELS bench TIMEOUT 3600)
