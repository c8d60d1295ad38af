// Reading and writing of 3D images through ITK's image IO (NRRD, NIfTI,
// MetaImage, DICOM series), for the volume and segmentation storage nodes.
// ITK keeps geometry in LPS (ITK Software Guide, "Image" section 4.1.4): origin
// and direction rows x and y change sign here, so that callers see RAS only.
// ITK types stay in the .cxx; this header needs none of them.
#ifndef vtkMRMLImageIOHelpers_h
#define vtkMRMLImageIOHelpers_h

#include "vtkMRMLImageGeometry.h"

#include <vtkSmartPointer.h>

#include <cstdint>
#include <map>
#include <string>

class vtkImageData;

namespace mrmlimageio
{
/// What an image file's header says, read without touching the voxels.
struct ImageInformation
{
  int Dimensions[3] = { 0, 0, 0 };
  int NumberOfComponents = 0;
  int ScalarType = 0; // VTK_UNSIGNED_CHAR, VTK_SHORT, ...
  vtkMRMLImageGeometry Geometry; // RAS
  std::map<std::string, std::string> MetaData; // the header's key/value strings
};

struct Image
{
  vtkSmartPointer<vtkImageData> Data; // origin 0, spacing 1, extent from 0
  vtkMRMLImageGeometry Geometry;     // RAS
  std::map<std::string, std::string> MetaData;
};

/// The largest number of voxel values (voxels times components) accepted.
constexpr int64_t MaximumNumberOfValues = int64_t(1) << 31;

/// Registers the NIfTI, NRRD, MetaImage and GDCM IO factories (once).
void RegisterImageIOFactories();

/// Reads a file's header and checks it: 3D (trailing axes of size 1 are
/// allowed), a supported voxel type, at most MaximumNumberOfValues values,
/// data not larger than the file can hold (and, for NIfTI and MetaImage, all
/// there), finite positive spacing and a finite, non-singular geometry.
/// NRRD, NIfTI-1 and MetaImage geometry numbers are checked before ITK parses
/// them, since ITK aborts or hangs on some. Throws std::runtime_error saying
/// what is wrong.
ImageInformation ReadImageInformation(const std::string& path);
/// Reads header and voxels (after the checks above). Throws std::runtime_error.
Image ReadImageFile(const std::string& path);
/// Reads a DICOM series: `path` is its folder (the series with the most files
/// is taken) or one file of it. Throws std::runtime_error.
Image ReadDICOMSeries(const std::string& path);
/// True for a folder, or for a file named .dcm / .ima.
bool IsDICOMPath(const std::string& path);

/// Writes a single- or multi-component image with its RAS geometry (written
/// as LPS) and string key/value pairs (NRRD and MetaImage keep them). The
/// format follows the extension. Throws std::runtime_error.
void WriteImageFile(vtkImageData* image, const vtkMRMLImageGeometry& geometry,
  const std::map<std::string, std::string>& metaData, const std::string& path, bool useCompression);

bool IsIntegerScalarType(int vtkScalarType);
/// Label maps must hold integers: integer images pass unchanged; a float
/// image whose values are all whole numbers in int range becomes VTK_INT;
/// anything else throws std::runtime_error("label map voxels must be integers...").
vtkSmartPointer<vtkImageData> ToIntegerLabels(vtkImageData* image);
} // namespace mrmlimageio

#endif
