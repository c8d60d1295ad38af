// Registration error measures as the source studies define them: TRE at
// targets (Fitzpatrick & West 2001), closest-point RMSE and its relative
// reduction -dRMSE = (RMSE_initial - RMSE_final) / RMSE_initial (the FFD
// thesis), and the fiducial storage error of the two-step workflow (Joeres,
// Mielke & Hansen: TRE increase from primary to secondary registration).
#ifndef lapnav_metrics_RegistrationErrors_h
#define lapnav_metrics_RegistrationErrors_h

#include <Eigen/Core>

#include <vector>

namespace lapnav
{
namespace metrics
{
using Points = std::vector<Eigen::Vector3d>;

/// |a_i - b_i| for each pair. Throws std::invalid_argument on mismatched counts
/// or non-finite coordinates.
std::vector<double> PointDistances(const Points& a, const Points& b);

/// Per-target error |T_estimated p - T_true p| of targets p in model
/// coordinates; both transforms map model to the same world.
std::vector<double> TargetRegistrationErrors(const Eigen::Matrix4d& estimated, const Eigen::Matrix4d& truth,
  const Points& targets);

/// Root mean square of the residuals |T f_moving - f_fixed| of paired fiducials.
double FiducialRegistrationError(const Eigen::Matrix4d& movingToFixed, const Points& moving, const Points& fixed);

/// (before - after) / before; throws std::invalid_argument when before <= 0.
double RelativeRmseReduction(double rmseBefore, double rmseAfter);

/// Per-target TRE increase from primary to secondary registration (secondary -
/// primary); positive means the secondary is worse.
std::vector<double> FiducialStorageErrors(const std::vector<double>& primaryTre, const std::vector<double>& secondaryTre);
} // namespace metrics
} // namespace lapnav

#endif
