# All dependencies come from Debian packages; scripts/bootstrap installs them.
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonMath CommonTransforms CommonMisc CommonExecutionModel
  IOCore IOLegacy IOXML IOXMLParser IOGeometry IOPLY FiltersCore FiltersGeneral ImagingCore)
find_package(ITK 5.2 REQUIRED COMPONENTS
  ITKCommon ITKIOImageBase ITKIONIFTI ITKIONRRD ITKIOMeta ITKIOGDCM ITKIOTransformBase
  ITKIOTransformHDF5 ITKIOTransformInsightLegacy ITKTransform
  # HDF5 itself: the transform storage node checks .h5 dataset sizes before ITK allocates them.
  ITKHDF5)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
# .mrb scene bundles. pkg-config, since Debian's libzip CMake file needs its
# command-line tools installed as well.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
