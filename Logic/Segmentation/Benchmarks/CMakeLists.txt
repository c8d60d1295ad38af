# bench_segmentation: load, segment, surface and export on the sample CT, each
# stage against an anchor measured in the same run (ITK's reader, ITK's
# connected-threshold region growing, VTK's discrete marching cubes, VTK's STL writer).
# Added by Modules/Segmentation (it needs the module logic).
# The ITK anchors build apart: ITK's headers bring their own copy of Eigen.
add_library(bench_segmentation_itk STATIC ItkAnchors.cxx)
target_include_directories(bench_segmentation_itk SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
target_link_libraries(bench_segmentation_itk PRIVATE ${ITK_LIBRARIES})
add_executable(bench_segmentation bench_segmentation.cxx)
target_compile_definitions(bench_segmentation PRIVATE LAPNAV_SHARED_DATA_DIR="${LAPNAV_SHARED_DATA_DIR}")
target_link_libraries(bench_segmentation PRIVATE LapNavSegmentationModuleLogic LapNavSegmentation bench_segmentation_itk
  VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore VTK::FiltersGeneral VTK::IOGeometry VTK::IOXML)
vtk_module_autoinit(TARGETS bench_segmentation MODULES VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore
  VTK::FiltersGeneral VTK::IOGeometry VTK::IOXML)
add_test(NAME bench_segmentation COMMAND bench_segmentation)
set_tests_properties(bench_segmentation PROPERTIES LABELS bench TIMEOUT 600)
