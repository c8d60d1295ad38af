// The pinhole camera with OpenCV's lens distortion model (Brown-Conrady radial
// and tangential terms, optionally rational and thin-prism: OpenCV calib3d
// "Camera Calibration and 3D Reconstruction"), and the calibration files
// SciKit-Surgery and NifTK read and write: OpenCV FileStorage YAML/XML and the
// plain text calib.intrinsics.txt, calib.distortion.txt, calib.l2r.4x4,
// calib.extrinsics.N.txt. Every overlay projects through this one model.
#ifndef lapnav_calibration_CameraModel_h
#define lapnav_calibration_CameraModel_h

#include <Eigen/Core>

#include <string>
#include <vector>

namespace lapnav
{
namespace calibration
{
using Pixels = std::vector<Eigen::Vector2d>;
using Points3 = std::vector<Eigen::Vector3d>;

struct CameraModel
{
  /// K = [fx s cx; 0 fy cy; 0 0 1], pixels; pixel (0, 0) is the centre of the
  /// top-left pixel, x to the right, y down (OpenCV's convention).
  Eigen::Matrix3d Intrinsics = Eigen::Matrix3d::Identity();
  /// OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]: 0, 4, 5,
  /// 8, 12 or 14 coefficients; empty means no distortion.
  std::vector<double> Distortion;
  /// Image size in pixels; 0 when unknown (plain text intrinsics carry none).
  int Width = 0;
  int Height = 0;

  /// Throws std::invalid_argument for a non-finite or non-positive focal
  /// length, a bad K layout, a distortion count OpenCV does not know, or a
  /// negative image size.
  void Validate() const;
  /// Camera coordinates (mm, x right, y down, z forward) to distorted pixels.
  /// Points with z <= 0 (behind the camera) give NaN pixels.
  Pixels Project(const Points3& pointsInCamera) const;
  Eigen::Vector2d Project(const Eigen::Vector3d& pointInCamera) const;
  /// The same after mapping by a 4x4 rigid model-to-camera transform.
  Pixels Project(const Points3& pointsInModel, const Eigen::Matrix4d& modelToCamera) const;
  /// Distorted pixels to the ideal (undistorted) pixels of the same K.
  Pixels Undistort(const Pixels& distortedPixels) const;
  /// Distorted pixels to normalised image coordinates (x/z, y/z).
  Pixels Normalize(const Pixels& distortedPixels) const;
  /// Reads an image, removes the lens distortion (same K) and writes the
  /// result atomically. Throws std::runtime_error naming an unreadable file.
  void UndistortImageFile(const std::string& input, const std::string& output) const;
};

/// A calibrated stereo pair. The rigid transform is named explicitly:
/// LeftToRight maps a point in left-camera coordinates to right-camera
/// coordinates, x_right = R x_left + T (OpenCV stereoCalibrate's R and T,
/// SciKit-Surgery's calib.l2r). RightToLeft() is its inverse.
struct StereoCalibration
{
  CameraModel Left;
  CameraModel Right;
  Eigen::Matrix4d LeftToRight = Eigen::Matrix4d::Identity();

  Eigen::Matrix4d RightToLeft() const;
  /// Distance between the optical centres, mm.
  double Baseline() const;
  void Validate() const;
};

// ---- files ---------------------------------------------------------------

/// A camera from OpenCV FileStorage (.yml, .yaml, .xml, .json; nodes
/// camera_matrix / distortion_coefficients / image_width / image_height, or
/// the first 3x3 matrix and the first 1xN matrix), or from plain text (.txt:
/// a 3x3 intrinsic matrix; distortion then from the calib.*distortion.txt
/// beside it when present). Throws std::runtime_error naming the file.
CameraModel ReadCameraModel(const std::string& path);
/// Plain text: a 3x3 intrinsics file and an optional distortion file (one row).
CameraModel ReadCameraModelText(const std::string& intrinsicsPath, const std::string& distortionPath = std::string());
/// OpenCV FileStorage, chosen by the extension (.yml, .yaml, .xml, .json); atomic.
void WriteCameraModel(const CameraModel& camera, const std::string& path);
/// calib.intrinsics.txt and calib.distortion.txt style files; atomic.
void WriteCameraModelText(const CameraModel& camera, const std::string& intrinsicsPath, const std::string& distortionPath);

/// Stereo calibration from a folder (calib.left.intrinsics.txt or
/// calib.left.intrinsic.txt, calib.left.distortion.txt, the same for right,
/// calib.l2r.txt or calib.l2r.4x4; or calib.stereo.yml) or from one
/// FileStorage file (left_*, right_*, l2r nodes as WriteStereoCalibration writes).
StereoCalibration ReadStereoCalibration(const std::string& folderOrFile);
/// Writes into `folder`: the plain text files (calib.left.intrinsics.txt,
/// calib.left.distortion.txt, calib.right.*, calib.l2r.4x4) and calib.stereo.yml.
/// Returns the paths written.
std::vector<std::string> WriteStereoCalibration(const StereoCalibration& stereo, const std::string& folder);

/// Whitespace-separated numbers, one matrix row per line; `#` comments and
/// blank lines ignored. Throws std::runtime_error naming file and line for
/// ragged rows, non-numbers, non-finite values or more than 100000 values.
Eigen::MatrixXd ReadMatrixText(const std::string& path);
/// Writes rows of numbers with `precision` significant digits; atomic.
void WriteMatrixText(const Eigen::MatrixXd& m, const std::string& path, int precision = 12);
/// The first (or the named) matrix of an OpenCV FileStorage file.
Eigen::MatrixXd ReadOpenCVMatrix(const std::string& path, const std::string& name = std::string());
/// A rigid 4x4 from text (.txt, .4x4) or FileStorage; checked to be rigid.
Eigen::Matrix4d ReadRigidTransform(const std::string& path);
} // namespace calibration
} // namespace lapnav

#endif
