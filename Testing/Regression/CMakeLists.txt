# Each folder holds a saved registration-workflow scene (scene.mrml with its
# data files) and baseline.json, the metrics `lapnav run <scene> --out` wrote
# when the baseline was made. The test re-runs every registration of the
# workflow from the scene's recordings and fails when a metric drifts past
# the baseline's relative tolerance. Re-make a baseline only on purpose:
#   lapnav run Testing/Regression/<case>/scene.mrml --out Testing/Regression/<case>/baseline.json
file(GLOB LAPNAV_REGRESSION_BASELINES RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*/baseline.json)
foreach(baseline ${LAPNAV_REGRESSION_BASELINES})
  get_filename_component(case ${baseline} DIRECTORY)
  add_test(NAME Regression.${case}
    COMMAND lapnav run ${CMAKE_CURRENT_SOURCE_DIR}/${case}/scene.mrml --baseline ${CMAKE_CURRENT_SOURCE_DIR}/${baseline})
  set_tests_properties(Regression.${case} PROPERTIES LABELS regression)
endforeach()
