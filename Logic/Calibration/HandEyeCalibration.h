// Hand-eye calibration of a tracked laparoscope: the fixed transform between
// the camera and the tracking marker on the scope (AX = XB) from tracked
// marker poses and board poses seen by the camera, solved by OpenCV's
// calibrateHandEye: Tsai and Lenz (IEEE TRA 1989, the default, as NifTK),
// Park and Martin (1994), Horaud and Dornaika (1995), Andreff et al. (1999),
// Daniilidis (dual quaternions, 1999).
#ifndef lapnav_calibration_HandEyeCalibration_h
#define lapnav_calibration_HandEyeCalibration_h

#include "CameraModel.h"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace lapnav
{
namespace calibration
{
enum class HandEyeMethod
{
  Tsai,
  Park,
  Horaud,
  Andreff,
  Daniilidis,
};

/// "tsai", "park", "horaud", "andreff", "daniilidis" (any case); throws
/// std::invalid_argument naming the value otherwise.
HandEyeMethod HandEyeMethodFromString(const std::string& name);
std::string HandEyeMethodToString(HandEyeMethod method);
std::vector<std::string> HandEyeMethodNames();

struct HandEyeOptions
{
  HandEyeMethod Method = HandEyeMethod::Tsai;
  /// Refuse pose sets whose largest marker rotation between two views is
  /// below this (degrees): AX = XB needs rotations about two distinct axes.
  double MinimumRotationDegrees = 10.0;
};

struct HandEyeResult
{
  /// X: a point in camera coordinates to marker coordinates (CameraToMarker).
  Eigen::Matrix4d CameraToMarker = Eigen::Matrix4d::Identity();
  /// The fixed board pose in the reference (tracker) frame implied by X,
  /// averaged over the views: BoardToReference_i = MarkerToReference_i X BoardToCamera_i.
  Eigen::Matrix4d BoardToReference = Eigen::Matrix4d::Identity();
  /// Reconstruction error: the board points mapped to the reference frame
  /// through each view's chain, against the averaged board pose; RMS in mm
  /// over every point of every view, and per view.
  double RmsReconstructionError = 0.0;
  std::vector<double> ViewReconstructionErrors;
  /// Projection error (when a camera and detected corners are given): the
  /// averaged board projected into each view through the tracked chain,
  /// against the detected corners; RMS in pixels, and per view. Empty otherwise.
  double RmsProjectionError = 0.0;
  std::vector<double> ViewProjectionErrors;
};

/// markerToReference[i] (tracked) and boardToCamera[i] (e.g. solvePnP) are the
/// same moment. `boardPoints` (board coordinates, mm) are used for the
/// reconstruction error; empty gives the board's 4 corners of a 100 mm square.
/// Throws std::invalid_argument for fewer than 3 views, mismatched counts,
/// non-rigid matrices or too little rotation.
HandEyeResult CalibrateHandEye(const std::vector<Eigen::Matrix4d>& markerToReference,
  const std::vector<Eigen::Matrix4d>& boardToCamera, const Points3& boardPoints = {},
  const HandEyeOptions& options = {});

/// The projection error of a hand-eye result: the averaged board projected
/// into each view through the tracked chain, against `imagePoints[i]` (paired
/// with `objectPoints[i]`). Fills RmsProjectionError and ViewProjectionErrors.
void AddProjectionErrors(HandEyeResult& result, const CameraModel& camera,
  const std::vector<Eigen::Matrix4d>& markerToReference, const std::vector<Points3>& objectPoints,
  const std::vector<Pixels>& imagePoints);

/// The rotation mean (chordal L2: the SVD projection of the summed rotation
/// matrices) and the mean translation of rigid transforms.
Eigen::Matrix4d AverageRigid(const std::vector<Eigen::Matrix4d>& transforms);
/// Inverse of a rigid 4x4.
Eigen::Matrix4d InvertRigid(const Eigen::Matrix4d& m);
} // namespace calibration
} // namespace lapnav

#endif
