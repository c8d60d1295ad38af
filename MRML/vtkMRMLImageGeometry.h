// vtkMRMLImageGeometry: where a voxel grid lies in RAS, as 3D Slicer's
// vtkMRMLVolumeNode keeps it (Libs/MRML/Core/vtkMRMLVolumeNode.h): Origin is
// the RAS position of voxel (0,0,0), Spacing the voxel size in mm along I, J
// and K, and IJKToRASDirections the unit RAS direction of each axis (column
// c is the direction of axis c). IJKToRAS = [directions * diag(spacing) | origin].
// Volume and segmentation nodes share it, so that the grid arithmetic, its
// `.mrml` attributes and transform hardening are written once.
#ifndef vtkMRMLImageGeometry_h
#define vtkMRMLImageGeometry_h

#include <vtkIndent.h>
#include <vtkSmartPointer.h>

#include <iosfwd>
#include <string>

class vtkAbstractTransform;
class vtkImageData;
class vtkMatrix4x4;

class vtkMRMLImageGeometry
{
public:
  /// Identity directions, unit spacing, origin at 0.
  vtkMRMLImageGeometry();

  const double* GetOrigin() const { return this->Origin; }
  void SetOrigin(const double origin[3]);
  const double* GetSpacing() const { return this->Spacing; }
  void SetSpacing(const double spacing[3]);
  /// dirs[row][column]: column c is the RAS direction of axis c (I, J, K).
  void GetIJKToRASDirections(double dirs[3][3]) const;
  void SetIJKToRASDirections(const double dirs[3][3]);

  void GetIJKToRASMatrix(vtkMatrix4x4* matrix) const;
  /// Splits the matrix into spacing (column lengths), unit directions and
  /// origin. Returns false, changing nothing, for a matrix that is singular,
  /// not finite or not affine.
  bool SetIJKToRASMatrix(vtkMatrix4x4* matrix);
  void GetRASToIJKMatrix(vtkMatrix4x4* matrix) const;

  /// "" when usable; else what is wrong ("spacing must be positive and finite", ...).
  std::string Validate() const;
  /// Exact comparison of every number.
  bool operator==(const vtkMRMLImageGeometry& other) const;
  bool operator!=(const vtkMRMLImageGeometry& other) const { return !(*this == other); }

  /// RAS bounding box of the voxel corners of `extent` (xmin xmax ymin ...).
  void GetRASBounds(const int extent[6], double bounds[6]) const;

  /// Writes Slicer's ` ijkToRASDirections`, ` spacing` and ` origin` attributes.
  void WriteXML(std::ostream& of, int indent) const;
  /// Reads one of those attributes; false when `name` is none of them.
  /// Throws std::runtime_error naming the attribute on a malformed value.
  bool ReadXMLAttribute(const char* name, const char* value);

  void PrintSelf(std::ostream& os, vtkIndent indent) const;

  /// True when `transform` is a vtkLinearTransform, or a general transform
  /// made only of linear pieces.
  static bool IsLinear(vtkAbstractTransform* transform);
  /// The 4x4 matrix of a transform for which IsLinear() holds.
  static void GetLinearMatrix(vtkAbstractTransform* transform, vtkMatrix4x4* matrix);

  /// Hardens `transform` (data -> world) into a grid and its voxels. Linear:
  /// IJKToRAS is pre-multiplied and the voxels are untouched. Non-linear: the
  /// grid stays and `image` is replaced by a resampling through the inverse
  /// transform (nearest neighbour or trilinear; 0 outside the old volume).
  /// Returns false (nothing changed) when the result would be singular.
  static bool HardenTransform(vtkAbstractTransform* transform, bool nearestNeighbour, vtkMRMLImageGeometry& geometry,
    vtkSmartPointer<vtkImageData>& image);

private:
  double Origin[3];
  double Spacing[3];
  double Directions[3][3];
};

#endif
