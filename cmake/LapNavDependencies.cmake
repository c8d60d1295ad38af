# All dependencies come from Debian packages; scripts/bootstrap installs them.
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonMath CommonTransforms CommonMisc CommonExecutionModel
  IOCore IOLegacy IOXML IOXMLParser IOGeometry IOPLY FiltersCore FiltersGeneral ImagingCore)
find_package(ITK 5.2 REQUIRED COMPONENTS
  ITKCommon ITKIOImageBase ITKIONIFTI ITKIONRRD ITKIOMeta ITKIOGDCM ITKIOTransformBase
  ITKIOTransformHDF5 ITKIOTransformInsightLegacy ITKTransform)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
