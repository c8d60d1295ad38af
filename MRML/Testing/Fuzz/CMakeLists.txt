# The loader fuzz test runs against the ASan/UBSan copy of the scene library.
set(_fuzz_lib LapNavMRML_asan)
if(LAPNAV_SANITIZE OR NOT LAPNAV_FUZZ_ASAN)
  set(_fuzz_lib LapNavMRML)
endif()
lapnav_add_gtest(NAME LapNavMRMLFuzzTests SOURCES vtkMRMLLoaderFuzzTest.cxx LIBRARIES ${_fuzz_lib})
if(LAPNAV_FUZZ_ASAN AND NOT LAPNAV_SANITIZE)
  target_compile_options(LapNavMRMLFuzzTests PRIVATE ${LAPNAV_SANITIZER_FLAGS})
endif()
