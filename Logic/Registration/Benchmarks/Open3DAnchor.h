// The optional Open3D anchor of bench_icp, behind a plain interface so that
// Open3D's headers stay in one translation unit (and out of the build when absent).
#ifndef LapNavOpen3DAnchor_h
#define LapNavOpen3DAnchor_h

#include "RegistrationTypes.h"

#include <optional>
#include <string>

namespace benchicp
{
/// "Open3D 0.16.1", or "" when the benchmark was built without it.
std::string Open3DVersion();

/// Open3D's RegistrationICP with TransformationEstimationPointToPlane from
/// the identity, on `threads` OpenMP threads (0: OpenMP's default); nullopt
/// when Open3D is not available.
std::optional<Eigen::Matrix4d> Open3DPointToPlane(const lapnav::registration::Points& moving,
                                                  const lapnav::registration::Points& fixedPoints,
                                                  const lapnav::registration::Points& fixedNormals,
                                                  double maximumCorrespondenceDistance, int maximumIterations,
                                                  int threads = 0);
} // namespace benchicp

#endif
