// Pivot calibration of a tracked pointer: the tip offset in the marker frame
// and the fixed pivot point in the reference frame from poses recorded while
// the tip rests in a divot. Algebraic one-step least squares
// [R_i  -I] [t; p] = -p_i (Yaniv, "Which pivot calibration?", SPIE MI 2015),
// and a RANSAC variant (Fischler and Bolles, CACM 1981) refitted on the inliers.
#ifndef lapnav_calibration_PivotCalibration_h
#define lapnav_calibration_PivotCalibration_h

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace lapnav
{
namespace calibration
{
enum class PivotMethod
{
  LeastSquares, ///< every pose, algebraic least squares
  Ransac,       ///< consensus of minimal two-pose solutions, then least squares on the inliers
};

/// "lsq" or "ransac"; throws std::invalid_argument naming the value otherwise.
PivotMethod PivotMethodFromString(const std::string& name);
std::string PivotMethodToString(PivotMethod method);

struct PivotOptions
{
  PivotMethod Method = PivotMethod::LeastSquares;
  /// Refuse pose sets whose largest rotation between two poses is below this
  /// (degrees): the tip offset along the unexplored axes is then undetermined.
  double MinimumRotationDegrees = 15.0;
  /// RANSAC: a pose is an inlier when its tip, mapped to the reference frame,
  /// lies within this distance (mm, 3D) of the pivot point of the candidate.
  double RansacInlierThreshold = 1.0;
  int RansacIterations = 1000;
  /// RANSAC: refuse when fewer than this fraction of the poses are inliers.
  double RansacMinimumInlierFraction = 0.5;
  /// RANSAC: seed of the sampler, so that a run is reproducible.
  unsigned RansacSeed = 20150217u;
};

struct PivotResult
{
  Eigen::Vector3d TipOffset = Eigen::Vector3d::Zero();  ///< tip in the tool (marker) frame, mm
  Eigen::Vector3d PivotPoint = Eigen::Vector3d::Zero(); ///< pivot in the reference frame, mm
  /// sqrt(mean_i |R_i t + p_i - pivot|^2): RMS of the 3D distances between
  /// each pose's tip and the pivot point (PLUS's "calibration error"), mm.
  double RmsDistance = 0.0;
  /// sqrt(sum of squared residual coordinates / (3 n)): the RMS of the linear
  /// system's residual entries (SciKit-Surgery's and NifTK's "residual error");
  /// equals RmsDistance / sqrt(3). mm.
  double RmsPerCoordinate = 0.0;
  double MaximumDistance = 0.0; ///< over the poses used, mm
  /// Largest rotation between two of the poses used, degrees.
  double RotationRangeDegrees = 0.0;
  /// |R_i t + p_i - pivot| for every input pose (outliers included), mm.
  std::vector<double> Distances;
  /// Which poses the final fit used (all of them for least squares).
  std::vector<bool> Inliers;
  std::size_t InlierCount = 0;
  /// Ratio of the largest to the smallest singular value of the system matrix.
  double ConditionNumber = 0.0;
};

/// Calibrates from ToolToReference poses (rigid 4x4, mm). Throws
/// std::invalid_argument for fewer than 3 poses, a non-finite or non-rigid
/// matrix ("pose 7 is not rigid"), or too little rotation ("rotation range
/// 3.2 degrees is below the 15 degrees needed"); std::runtime_error when
/// RANSAC finds no consensus.
PivotResult CalibratePivot(const std::vector<Eigen::Matrix4d>& toolToReference, const PivotOptions& options = {});

struct MultiplePivotResult
{
  Eigen::Vector3d TipOffset = Eigen::Vector3d::Zero(); ///< one tip, tool frame, mm
  /// One pivot point per divot (landmark), reference frame, mm, in the order
  /// found (largest consensus first).
  std::vector<Eigen::Vector3d> PivotPoints;
  /// Per input pose: the index of its pivot, or -1 when it belongs to none.
  std::vector<int> Assignment;
  std::vector<std::size_t> PosesPerPivot;
  std::vector<double> RmsDistancePerPivot; ///< mm, 3D
  std::vector<double> RotationRangePerPivot; ///< degrees
  double RmsDistance = 0.0;      ///< over every assigned pose, mm, 3D
  double RmsPerCoordinate = 0.0; ///< the same per coordinate (RmsDistance / sqrt(3)), mm
  double RotationRangeDegrees = 0.0; ///< over every assigned pose
  /// Per input pose, distance of its tip to its pivot (to the nearest pivot when unassigned), mm.
  std::vector<double> Distances;
};

/// A recording in which the tip rests in several divots in turn (landmarks
/// touched by pivoting): `pivotCount` pivots found one after another by
/// RANSAC on the poses not yet assigned (sequential RANSAC, Vincent and
/// Laganiere 2001), then one least-squares fit of the common tip offset and
/// every pivot point, [R_i  -E_k(i)] [t; p_1..p_K] = -p_i. Each pivot needs
/// `minimumPosesPerPivot` inliers. Throws like CalibratePivot, and
/// std::runtime_error naming how many pivots were found when fewer than asked.
MultiplePivotResult CalibrateMultiplePivots(const std::vector<Eigen::Matrix4d>& toolToReference, int pivotCount,
  const PivotOptions& options = {}, std::size_t minimumPosesPerPivot = 10);

/// Largest angle (degrees) between the rotations of two poses; exact for up to
/// 2000 poses, over an even subsample of 2000 beyond that.
double RotationRangeDegrees(const std::vector<Eigen::Matrix4d>& poses);

/// Throws std::invalid_argument naming `what` unless `m` is finite, has the
/// bottom row 0 0 0 1 and an orthonormal, right-handed rotation (tolerance 1e-3).
void CheckRigid(const Eigen::Matrix4d& m, const std::string& what);
} // namespace calibration
} // namespace lapnav

#endif
