// Paired-point (fiducial) registration: the least-squares rigid transform
// from three or more corresponding points by the SVD of their cross-covariance
// (Arun, Huang and Blostein, IEEE PAMI 1987) with the determinant correction
// against reflections and the optional similarity scale of Umeyama (IEEE PAMI 1991).
#ifndef LapNavPairedPointRegistration_h
#define LapNavPairedPointRegistration_h

#include "RegistrationTypes.h"

namespace lapnav::registration
{

struct PairedPointOptions
{
  /// Estimate an isotropic scale as well (Umeyama); otherwise the scale is 1.
  bool similarity = false;
  /// Empty, or one finite weight >= 0 per pair (at least three positive).
  /// Zero-weight pairs take no part in the fit but still get a residual.
  std::vector<double> weights;
  /// Refuse point sets whose centred, weighted coordinates have a second
  /// singular value below this fraction of the first: the rotation about
  /// their common line is then undetermined. 1e-2 means that three fiducials
  /// 100 mm apart must leave the line joining them by at least about 1 mm.
  double collinearityTolerance = 1e-2;
  /// Two points of one set closer than this (mm) are duplicates and refused.
  double duplicateTolerance = 1e-6;
};

struct PairedPointResult
{
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity(); ///< fixed <- moving
  double scale = 1.0;
  /// Fiducial registration error: sqrt(sum w_i |r_i|^2 / sum w_i), the plain
  /// RMS of the residual lengths when no weights are given.
  double fre = 0.0;
  Points residuals;                   ///< r_i = fixed_i - transform(moving_i), mm
  std::vector<double> residualLengths; ///< |r_i|, mm
};

/// Registers `moving` onto `fixed` (same length, pair i corresponds).
/// Throws std::invalid_argument: "fewer than three", "counts differ",
/// "NaN or infinite", "duplicate", "collinear", "weight".
PairedPointResult RegisterPairedPoints(const Points& fixed, const Points& moving, const PairedPointOptions& options = {});

struct LeaveOneOutOptions
{
  /// The suspect is the pair whose removal leaves the most consistent set
  /// (smallest FRE of the others). It is flagged when its leave-one-out error
  /// exceeds both `ratioToExpected` times the error expected for a correctly
  /// placed fiducial, sqrt(FLE^2 + TRE^2) with FLE estimated from the others'
  /// FRE and TRE predicted at it from the others' layout (Fitzpatrick 1998),
  /// and `minimumError` (mm), so that sub-millimetre noise is never flagged.
  double ratioToExpected = 3.0;
  double minimumError = 2.0;
};

struct LeaveOneOutResult
{
  /// errors[i] = |fixed_i - T_(-i)(moving_i)|, T_(-i) registered without pair i;
  /// NaN when the other pairs alone are degenerate (pair i is then indispensable).
  std::vector<double> errors;
  Points errorVectors;              ///< fixed_i - T_(-i)(moving_i); NaN as above
  std::vector<double> freWithout;     ///< FRE of T_(-i) over the other pairs
  std::vector<double> expectedErrors; ///< error expected at pair i if it were placed right (see above)
  double medianError = 0.0;           ///< median of the finite errors
  int suspect = -1;                   ///< the pair most likely moved or mis-picked, -1 if none
};

/// Leave-one-out analysis of a fiducial set (needs at least four pairs).
/// Only the largest error can be flagged: re-run without it to look for a second.
LeaveOneOutResult LeaveOneOut(const Points& fixed, const Points& moving, const PairedPointOptions& options = {},
                              const LeaveOneOutOptions& leaveOneOutOptions = {});

} // namespace lapnav::registration

#endif
