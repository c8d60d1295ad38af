# bench_reconstruction: time per 720x576 pair against OpenCV's own pipeline.
add_executable(bench_reconstruction bench_reconstruction.cxx)
target_link_libraries(bench_reconstruction PRIVATE LapNavReconstruction opencv_core opencv_imgproc opencv_calib3d)
add_test(NAME bench_reconstruction COMMAND bench_reconstruction)
set_tests_properties(bench_reconstruction PROPERTIES LABELS bench TIMEOUT 600)
