// Camera calibration from planar boards: chessboard corners (OpenCV
// findChessboardCorners + cornerSubPix) or ChArUco corners (Garrido-Jurado et
// al., Pattern Recognition 2014; OpenCV aruco), intrinsics and distortion by
// Zhang's method (IEEE PAMI 2000, OpenCV calibrateCamera), stereo calibration
// (OpenCV stereoCalibrate) and Bouguet's rectification (OpenCV stereoRectify).
#ifndef lapnav_calibration_CameraCalibration_h
#define lapnav_calibration_CameraCalibration_h

#include "CameraModel.h"

#include <Eigen/Core>

#include <functional>
#include <string>
#include <vector>

namespace lapnav
{
namespace calibration
{
enum class BoardType
{
  Chessboard, ///< Columns x Rows inner corners
  ChArUco,    ///< Columns x Rows squares, ArUco markers in the white squares
};

struct BoardSpec
{
  BoardType Type = BoardType::Chessboard;
  int Columns = 9; ///< chessboard: inner corners along x; ChArUco: squares along x
  int Rows = 6;    ///< chessboard: inner corners along y; ChArUco: squares along y
  double SquareSize = 1.0; ///< mm
  double MarkerSize = 0.0; ///< ChArUco marker side, mm (< SquareSize)
  /// ChArUco dictionary, OpenCV's name ("DICT_4X4_50", "DICT_5X5_100", ...).
  std::string Dictionary = "DICT_4X4_50";

  /// Throws std::invalid_argument for sizes out of range or an unknown dictionary.
  void Validate() const;
  /// Number of corners a full view has (chessboard: Columns*Rows, ChArUco: (Columns-1)*(Rows-1)).
  int CornerCount() const;
  /// Board coordinates (mm, z = 0) of corner `id`: x along Columns, id = x + y * (columns of corners).
  Eigen::Vector3d CornerPosition(int id) const;
};

/// "chessboard" or "charuco"; throws std::invalid_argument otherwise.
BoardType BoardTypeFromString(const std::string& name);
/// Parses "9x6" into columns and rows; throws std::invalid_argument.
void ParseBoardSize(const std::string& text, int& columns, int& rows);

/// The corners found in one image (or read from files), paired by id.
struct BoardView
{
  std::string Name; ///< the image file or view label
  std::vector<int> Ids;
  Points3 ObjectPoints; ///< board coordinates, mm
  Pixels ImagePoints;   ///< pixels, distorted (as seen)
};

struct DetectionResult
{
  bool Found = false;
  int Width = 0;
  int Height = 0;
  BoardView View;
};

struct DetectionOptions
{
  /// Half-size of cornerSubPix's search window for chessboards, pixels. 11 is
  /// OpenCV's sample value and what SciKit-Surgery uses (the reference
  /// calibrations were made with it); 0 adapts it to half the smallest corner
  /// spacing in the view, so that no neighbouring corner enters the window.
  int SubpixelWindow = 11;
};

/// Finds the board in an image file. Throws std::runtime_error when the file
/// is not a readable image ("'x.txt' is not a readable image"); returns
/// Found = false when the board is not (fully, for a chessboard) visible.
/// ChArUco views need at least 6 interpolated corners.
DetectionResult DetectBoard(const std::string& imagePath, const BoardSpec& board, const DetectionOptions& options = {});

/// Draws a ChArUco board image (white margin `marginPixels`), for printing
/// and for tests; writes it atomically as PNG.
void WriteCharucoBoardImage(const BoardSpec& board, int width, int height, int marginPixels, const std::string& path);

using ProgressCallback = std::function<void(double fraction, const std::string& stage)>;

struct CameraCalibrationOptions
{
  /// 4 (k1 k2 p1 p2, NifTK's and Thompson et al.'s choice), 5 (+k3, OpenCV's
  /// default) or 8 (rational model).
  int DistortionCoefficients = 5;
  bool FixAspectRatio = false;
  bool ZeroTangentDistortion = false;
  bool FixPrincipalPoint = false;
  /// Zhang's method needs 3 views for K with skew; fewer is refused.
  int MinimumViews = 3;
  /// Views need at least this many corners (ChArUco views may be partial).
  int MinimumCornersPerView = 6;
};

struct CameraCalibrationResult
{
  CameraModel Camera;
  /// OpenCV's figure: sqrt(sum of squared reprojection distances / number of
  /// points) over every corner of every view, pixels.
  double RmsReprojectionError = 0.0;
  /// Per view: sqrt(mean squared reprojection distance), pixels.
  std::vector<double> ViewRmsErrors;
  /// Per view: the board pose, board to camera (a point on the board, mm, to camera coordinates).
  std::vector<Eigen::Matrix4d> BoardToCamera;
  std::vector<std::string> ViewNames;
};

/// Calibrates from views of one camera (image size in pixels). Throws
/// std::invalid_argument for too few views ("3 views are needed, got 2"),
/// mismatched point counts, non-finite points or a bad size.
CameraCalibrationResult CalibrateCamera(const std::vector<BoardView>& views, int width, int height,
  const CameraCalibrationOptions& options = {});

/// Per-view reprojection errors of `camera` for known board poses: RMS over
/// the view's corners, pixels.
std::vector<double> ReprojectionErrors(const CameraModel& camera, const std::vector<BoardView>& views,
  const std::vector<Eigen::Matrix4d>& boardToCamera);

/// The board pose in one view for a known camera (OpenCV solvePnP, iterative).
Eigen::Matrix4d EstimateBoardPose(const CameraModel& camera, const BoardView& view);

struct StereoCalibrationOptions
{
  CameraCalibrationOptions Mono;
  /// Keep each camera's own calibration fixed and estimate only the
  /// left-to-right transform; otherwise refine everything together from the
  /// mono calibrations (OpenCV CALIB_USE_INTRINSIC_GUESS).
  bool FixIntrinsics = false;
};

struct StereoCalibrationResult
{
  StereoCalibration Stereo;
  /// stereoCalibrate's figure over both cameras' corners, pixels.
  double RmsReprojectionError = 0.0;
  CameraCalibrationResult Left;  ///< mono calibration of the left views
  CameraCalibrationResult Right; ///< mono calibration of the right views
  Eigen::Matrix3d Essential = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d Fundamental = Eigen::Matrix3d::Zero();
  /// Views used: pairs in which both cameras saw at least MinimumCornersPerView common corners.
  std::vector<std::string> PairNames;
};

/// left[i] and right[i] are the same moment; only corner ids seen in both are
/// used. Throws std::invalid_argument for mismatched counts ("4 left views but
/// 5 right views") or too few pairs.
StereoCalibrationResult CalibrateStereo(const std::vector<BoardView>& left, const std::vector<BoardView>& right,
  int width, int height, const StereoCalibrationOptions& options = {});

struct StereoRectification
{
  Eigen::Matrix3d LeftRotation = Eigen::Matrix3d::Identity();  ///< R1: left camera to rectified left
  Eigen::Matrix3d RightRotation = Eigen::Matrix3d::Identity(); ///< R2: right camera to rectified right
  Eigen::Matrix<double, 3, 4> LeftProjection = Eigen::Matrix<double, 3, 4>::Zero();  ///< P1
  Eigen::Matrix<double, 3, 4> RightProjection = Eigen::Matrix<double, 3, 4>::Zero(); ///< P2
  Eigen::Matrix4d DisparityToDepth = Eigen::Matrix4d::Zero(); ///< Q
};

/// Bouguet's rectification; alpha -1 is OpenCV's default scaling, 0 keeps
/// only valid pixels, 1 keeps every source pixel. Needs the image size.
StereoRectification RectifyStereo(const StereoCalibration& stereo, double alpha = -1.0);

/// R1, R2, P1, P2 and Q as OpenCV FileStorage (.yml, .xml), atomic.
void WriteStereoRectification(const StereoRectification& rectification, const std::string& path);

/// Writes the rectified left and right images of one pair (PNG, atomic).
void RectifyImageFiles(const StereoCalibration& stereo, const StereoRectification& rectification,
  const std::string& leftInput, const std::string& rightInput, const std::string& leftOutput,
  const std::string& rightOutput);
} // namespace calibration
} // namespace lapnav

#endif
