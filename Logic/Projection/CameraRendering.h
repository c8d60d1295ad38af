// One camera for projection and rendering: a VTK camera whose projection
// matrix reproduces OpenCV's pinhole model (fx, fy, cx, cy; a skew in K is
// ignored, as cv::projectPoints ignores it; pixel (0, 0)
// the centre of the top-left pixel, y down), so that rendered vertices land
// where cv::projectPoints puts them. The matrix is the OpenGL frustum of the
// intrinsics (as in Hartley and Zisserman's K mapped to normalised device
// coordinates; cf. SciKit-Surgery VTK's set_camera_intrinsics, which uses the
// view angle and window centre instead and so cannot express fx != fy).
// Lens distortion is applied afterwards to the rendered image (see Overlay.h).
#ifndef lapnav_projection_CameraRendering_h
#define lapnav_projection_CameraRendering_h

#include "CameraModel.h"

#include <Eigen/Core>

class vtkCamera;

namespace lapnav
{
namespace projection
{
/// The 4x4 OpenGL projection (camera in VTK's view coordinates: x right, y
/// up, looking down -z) that maps a point to the NDC of the OpenCV pixel of
/// `camera` in a width x height window. Throws std::invalid_argument for
/// a bad camera, size or clipping range (0 < nearMm < farMm).
Eigen::Matrix4d OpenGLProjectionMatrix(const calibration::CameraModel& camera, int width, int height,
  double nearMm, double farMm);

/// Sets `vtkCam` to the camera at the origin of OpenCV camera coordinates
/// (looking along +z, image y down) with the explicit projection above. Put
/// actors in camera coordinates (their user matrix = ModelToCamera).
void ApplyCameraModel(vtkCamera* vtkCam, const calibration::CameraModel& camera, int width, int height,
  double nearMm, double farMm);

/// A near and far plane that enclose axis-aligned `bounds` (xmin xmax ymin
/// ymax zmin zmax, camera coordinates) with a margin; near >= 0.1 mm.
Eigen::Vector2d ClippingRangeFor(const double bounds[6]);
} // namespace projection
} // namespace lapnav

#endif
