// Conversions between VTK poly data and the registration types, so the
// algorithms stay free of VTK's pipeline while callers keep using vtkPolyData.
#ifndef LapNavRegistrationVtk_h
#define LapNavRegistrationVtk_h

#include "RegistrationTypes.h"

class vtkMatrix4x4;
class vtkPolyData;

namespace lapnav::registration
{

/// The points of `polyData` as a point set (no cells needed).
Points PointsFromPolyData(vtkPolyData* polyData);

/// Points, triangles (polygons fan-triangulated, strips split) and the
/// point normals array when there is one. Lines and vertices are ignored.
/// Throws std::invalid_argument on a null input or NaN/inf coordinates.
Surface SurfaceFromPolyData(vtkPolyData* polyData);

/// Copies a 4x4 matrix into / out of VTK's.
void ToVtkMatrix(const Eigen::Matrix4d& transform, vtkMatrix4x4* matrix);
Eigen::Matrix4d FromVtkMatrix(vtkMatrix4x4* matrix);

} // namespace lapnav::registration

#endif
