# All dependencies come from Debian packages; scripts/bootstrap installs them.
# Qt first: VTK's GUISupportQt module links Qt5::Widgets.
find_package(Qt5 5.15 REQUIRED COMPONENTS Widgets Test)
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonMath CommonTransforms CommonMisc CommonExecutionModel
  IOCore IOLegacy IOXML IOXMLParser IOGeometry IOPLY IOImage FiltersCore FiltersGeneral FiltersGeometry
  FiltersModeling FiltersSources FiltersPoints FiltersExtraction FiltersHybrid ImagingCore ImagingGeneral
  ImagingStencil ImagingMorphological ImagingStatistics
  # Off-screen pictures (documentation, reports, overlays).
  RenderingCore RenderingOpenGL2 RenderingFreeType RenderingAnnotation InteractionStyle
  # The Qt application's views.
  GUISupportQt)
find_package(ITK 5.2 REQUIRED COMPONENTS
  ITKCommon ITKIOImageBase ITKIONIFTI ITKIONRRD ITKIOMeta ITKIOGDCM ITKIOTransformBase
  ITKIOTransformHDF5 ITKIOTransformInsightLegacy ITKTransform
  # Segmentation.
  ITKImageFilterBase ITKImageIntensity ITKThresholding ITKSmoothing ITKImageGradient ITKImageFeature
  ITKCurvatureFlow ITKAnisotropicSmoothing ITKFastMarching ITKLevelSets ITKRegionGrowing ITKConnectedComponents
  ITKBinaryMathematicalMorphology ITKMathematicalMorphology ITKDistanceMap ITKImageStatistics ITKLabelMap
  ITKImageGrid ITKImageLabel
  # The B-spline point-set registration anchor of the deformation benchmark.
  ITKOptimizersv4 ITKMetricsv4 ITKRegistrationMethodsv4 ITKRegistrationCommon ITKOptimizers ITKMesh
  # HDF5 itself: the transform storage node checks .h5 dataset sizes before ITK allocates them.
  ITKHDF5)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Calibration (chessboard and ChArUco) and stereo reconstruction.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d aruco)
# Tracking: Debian's OpenIGTLink 1.11 ships an old-style config without targets.
find_package(OpenIGTLink REQUIRED PATHS /usr/lib/openigtlink NO_DEFAULT_PATH)
if(NOT TARGET LapNav::OpenIGTLink)
  find_library(LAPNAV_OPENIGTLINK_LIBRARY NAMES OpenIGTLink HINTS ${OpenIGTLink_LIBRARY_DIRS} REQUIRED)
  add_library(LapNav::OpenIGTLink INTERFACE IMPORTED)
  set_target_properties(LapNav::OpenIGTLink PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${OpenIGTLink_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${LAPNAV_OPENIGTLINK_LIBRARY};Threads::Threads")
endif()
find_package(nlohmann_json 3 REQUIRED)
# .mrb scene bundles. pkg-config, since Debian's libzip CMake file needs its
# command-line tools installed as well.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
