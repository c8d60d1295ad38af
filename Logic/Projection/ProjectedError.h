// Projected error, the liver paper's validation (Thompson et al., SPIE 2015,
// section 3.5): landmarks picked on the video against their model
// counterparts projected through the camera; the on-screen error in pixels,
// and back-projected to millimetres on the plane parallel to the image at the
// model point's depth; RMS and maximum. The best case for a rigid
// registration is computed beside it: the model landmarks registered by
// Procrustes (Arun et al. 1987) onto the landmarks triangulated from stereo.
#ifndef lapnav_projection_ProjectedError_h
#define lapnav_projection_ProjectedError_h

#include "CameraModel.h"

#include <Eigen/Core>

#include <vector>

namespace lapnav
{
namespace projection
{
struct LandmarkError
{
  Eigen::Vector2d ProjectedPixel = Eigen::Vector2d::Zero(); ///< the model point's (distorted) pixel
  double Pixels = 0.0;      ///< |projected - picked|
  double Millimetres = 0.0; ///< on the plane z = model point's depth
};

struct ProjectedErrorResult
{
  std::vector<LandmarkError> Landmarks;
  double RmsPixels = 0.0;
  double MaximumPixels = 0.0;
  double RmsMillimetres = 0.0;
  double MaximumMillimetres = 0.0;
};

/// `modelPointsInCamera` (mm, OpenCV camera axes, in front of the camera)
/// against `pickedPixels` (distorted video pixels), pair i corresponding.
/// Throws std::invalid_argument: "counts differ", "no landmark", "NaN",
/// "behind the camera".
ProjectedErrorResult ComputeProjectedError(const calibration::CameraModel& camera,
  const std::vector<Eigen::Vector3d>& modelPointsInCamera, const std::vector<Eigen::Vector2d>& pickedPixels);

struct BestCaseResult
{
  Eigen::Matrix4d ModelToCamera = Eigen::Matrix4d::Identity(); ///< the Procrustes fit
  double FiducialRegistrationError = 0.0; ///< mm, of the fit in 3D
  ProjectedErrorResult Error;             ///< projected error at that fit
};

/// The best rigid registration of `modelPoints` (model coordinates) onto
/// `triangulatedInCamera` (the same landmarks from stereo, camera
/// coordinates) and its projected error against `pickedPixels`. At least
/// three non-collinear landmarks.
BestCaseResult BestCaseProjectedError(const calibration::CameraModel& camera,
  const std::vector<Eigen::Vector3d>& modelPoints, const std::vector<Eigen::Vector3d>& triangulatedInCamera,
  const std::vector<Eigen::Vector2d>& pickedPixels);
} // namespace projection
} // namespace lapnav

#endif
