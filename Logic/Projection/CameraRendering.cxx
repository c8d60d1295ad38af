#include "CameraRendering.h"

#include <vtkCamera.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace lapnav
{
namespace projection
{
Eigen::Matrix4d OpenGLProjectionMatrix(const calibration::CameraModel& camera, int width, int height,
  double nearMm, double farMm)
{
  camera.Validate();
  if (width <= 0 || height <= 0)
  {
    throw std::invalid_argument("window size " + std::to_string(width) + "x" + std::to_string(height) +
      " must be positive");
  }
  if (!(nearMm > 0.0) || !(farMm > nearMm) || !std::isfinite(farMm))
  {
    throw std::invalid_argument("clipping range must satisfy 0 < near < far (got " + std::to_string(nearMm) + ", " +
      std::to_string(farMm) + ")");
  }
  const Eigen::Matrix3d& k = camera.Intrinsics;
  const double w = width;
  const double h = height;
  // View coordinates are (x, -y, -z) of OpenCV's camera; the display pixel
  // centre of OpenCV pixel u is u + 0.5, and display y runs upwards.
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * k(0, 0) / w;
  // K(0, 1), the skew, is ignored as cv::projectPoints ignores it.
  p(0, 2) = 1.0 - 2.0 * (k(0, 2) + 0.5) / w;
  p(1, 1) = 2.0 * k(1, 1) / h;
  p(1, 2) = 2.0 * (k(1, 2) + 0.5) / h - 1.0;
  p(2, 2) = -(farMm + nearMm) / (farMm - nearMm);
  p(2, 3) = -2.0 * farMm * nearMm / (farMm - nearMm);
  p(3, 2) = -1.0;
  return p;
}

void ApplyCameraModel(vtkCamera* vtkCam, const calibration::CameraModel& camera, int width, int height,
  double nearMm, double farMm)
{
  if (!vtkCam)
  {
    throw std::invalid_argument("ApplyCameraModel: no VTK camera");
  }
  const Eigen::Matrix4d p = OpenGLProjectionMatrix(camera, width, height, nearMm, farMm);
  vtkNew<vtkMatrix4x4> m;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      m->SetElement(r, c, p(r, c));
    }
  }
  vtkCam->SetPosition(0.0, 0.0, 0.0);
  vtkCam->SetFocalPoint(0.0, 0.0, 1.0);
  vtkCam->SetViewUp(0.0, -1.0, 0.0);
  vtkCam->SetClippingRange(nearMm, farMm);
  vtkCam->SetExplicitProjectionTransformMatrix(m);
  vtkCam->SetUseExplicitProjectionTransformMatrix(true);
}

Eigen::Vector2d ClippingRangeFor(const double bounds[6])
{
  double zmin = bounds[4];
  double zmax = bounds[5];
  if (!std::isfinite(zmin) || !std::isfinite(zmax) || zmax < zmin)
  {
    return { 1.0, 1000.0 };
  }
  const double nearMm = std::max(0.1, 0.5 * zmin);
  const double farMm = std::max(nearMm * 2.0, 2.0 * zmax + 1.0);
  return { nearMm, farMm };
}
} // namespace projection
} // namespace lapnav
