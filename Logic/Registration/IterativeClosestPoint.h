// Iterative closest point registration of a moving point set to a fixed
// surface (Besl and McKay, IEEE PAMI 1992): point-to-point and
// point-to-surface (closest point on the triangle mesh, as VTK's and NifTK's
// ICP) with the Arun/Umeyama update and Besl and McKay's acceleration, point-to-plane with the linearised
// small-angle least-squares step (Chen and Medioni, IVC 1992; Low 2004), and
// trimming of the worst pairs (trimmed ICP, Chetverikov et al., ICPR 2002).
#ifndef LapNavIterativeClosestPoint_h
#define LapNavIterativeClosestPoint_h

#include "RegistrationTypes.h"

#include <functional>
#include <limits>
#include <optional>

namespace lapnav::registration
{

enum class IcpMethod
{
  PointToPoint,  ///< closest fixed point (the surface's points or vertices)
  PointToPlane,  ///< distance to the tangent plane at the closest fixed point
  PointToSurface ///< closest point on the fixed triangles
};

enum class IcpStopReason
{
  ConvergedRms,       ///< relative change of the RMS below relativeRmsTolerance
  ConvergedTransform, ///< last step below both rotation and translation tolerances
  MaximumIterations,  ///< maximumIterations steps taken without converging
  TooFewInliers,      ///< fewer inlier pairs than the method needs (3, or 6 for point-to-plane)
  Degenerate          ///< the inliers do not determine a transform (e.g. all on one plane for point-to-plane)
};

struct IcpOptions
{
  IcpMethod method = IcpMethod::PointToPoint;
  int maximumIterations = 100;
  /// Converged when |RMS_k - RMS_(k-1)| <= relativeRmsTolerance * RMS_(k-1).
  double relativeRmsTolerance = 1e-6;
  /// Converged when the last step rotated by less than this (degrees) ...
  double rotationTolerance = 1e-3;
  /// ... and moved the moving points' centroid by less than this (mm).
  double translationTolerance = 1e-3;
  /// Pairs farther apart than this (mm) are outliers.
  double maximumCorrespondenceDistance = std::numeric_limits<double>::infinity();
  /// In (0, 1]: keep only this fraction of the closest pairs (trimmed ICP).
  double trimmedFraction = 1.0;
  /// fixed <- moving transform to start from (rigid or similarity).
  Eigen::Matrix4d initialTransform = Eigen::Matrix4d::Identity();
  /// Estimate an isotropic scale as well.
  bool similarity = false;
  /// Point-to-point and point-to-surface, rigid: extrapolate along consistent
  /// steps (Besl and McKay 1992, section IV.C); an extrapolation that does not
  /// lower the error is undone.
  bool accelerate = true;
  /// Hidden-surface removal: a camera or pointer position in fixed
  /// coordinates; only the part of the fixed surface facing it is used.
  std::optional<Eigen::Vector3d> visibleFrom;
  /// With visibleFrom and triangles: also drop faces hidden behind others.
  bool visibilityRayCasting = false;
  /// Threads for the closest-point search (1 = the calling thread only).
  int threads = 1;
  /// Called after each transform update with the number of updates so far
  /// and the RMS of the correspondences it was computed from (mm), on the
  /// calling thread: progress for a GUI, which can only bound the fraction
  /// done by maximumIterations since convergence comes earlier.
  std::function<void(int iterations, double rms)> iterationCallback;
};

struct IcpResult
{
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity(); ///< fixed <- moving
  double scale = 1.0;
  /// RMS residual over the inliers at the final transform: closest-point
  /// distance, or the point-to-plane distance for PointToPlane (mm).
  double rms = 0.0;
  double inlierFraction = 0.0; ///< inliers / moving points at the final transform
  int iterations = 0;          ///< transform updates made
  IcpStopReason stopReason = IcpStopReason::MaximumIterations;
  std::string message; ///< why it stopped, in words
  /// Per moving point at the final transform: the residual as for rms, and
  /// whether the pair counted as an inlier.
  std::vector<double> residuals;
  std::vector<unsigned char> inliers;
};

/// Registers `moving` onto `fixed`. PointToPoint and PointToPlane use
/// fixed.points (PointToPlane its normals, else vertex normals from the
/// triangles, else normals estimated from 10 neighbours); PointToSurface needs
/// triangles. Throws std::invalid_argument on bad input: "empty", "NaN or
/// infinite", "at least", "no triangles", "normals", "option".
IcpResult RegisterIcp(const Points& moving, const Surface& fixed, const IcpOptions& options = {});

/// Short name of a stop reason ("converged (RMS)", ...).
std::string ToString(IcpStopReason reason);
std::string ToString(IcpMethod method);

} // namespace lapnav::registration

#endif
