// Expected fiducial and target registration errors of paired-point rigid
// registration from the fiducial localisation error (Fitzpatrick, West and
// Maurer, IEEE TMI 1998, eqs. 10-11; first order, isotropic and independent FLE).
//
// Convention: `fle` is the RMS three-dimensional localisation error,
// FLE^2 = E|e|^2 = sigma_x^2 + sigma_y^2 + sigma_z^2 (3 sigma^2 when each axis
// has standard deviation sigma), not a per-axis value. When both point sets
// carry localisation error, pass sqrt(FLE_fixed^2 + FLE_moving^2).
#ifndef LapNavFiducialErrors_h
#define LapNavFiducialErrors_h

#include "RegistrationTypes.h"

#include <cstddef>

namespace lapnav::registration
{

/// E[FRE^2] ~= (1 - 2/N) FLE^2.
double ExpectedFreSquared(std::size_t fiducialCount, double fle);

/// FLE estimated back from a measured FRE: FRE / sqrt(1 - 2/N).
double EstimateFleFromFre(std::size_t fiducialCount, double fre);

/// E[TRE^2(r)] ~= FLE^2 / N (1 + 1/3 sum_k d_k^2 / f_k^2), k over the three
/// principal axes of the fiducial configuration through its centroid, d_k the
/// distance of `target` from axis k, f_k the RMS distance of the fiducials
/// from axis k. Needs >= 3 non-collinear fiducials (std::invalid_argument otherwise).
double ExpectedTreSquared(const Points& fiducials, const Eigen::Vector3d& target, double fle);

/// sqrt(ExpectedTreSquared) for each target.
std::vector<double> ExpectedTre(const Points& fiducials, const Points& targets, double fle);

} // namespace lapnav::registration

#endif
