#include "Open3DAnchor.h"

#include <open3d/Open3D.h>

#include <omp.h>

namespace benchicp
{
std::string Open3DVersion()
{
  return std::string("Open3D ") + OPEN3D_VERSION;
}

std::optional<Eigen::Matrix4d> Open3DPointToPlane(const lapnav::registration::Points& moving,
                                                  const lapnav::registration::Points& fixedPoints,
                                                  const lapnav::registration::Points& fixedNormals,
                                                  double maximumCorrespondenceDistance, int maximumIterations,
                                                  int threads)
{
  static const int defaultThreads = omp_get_max_threads();
  omp_set_num_threads(threads > 0 ? threads : defaultThreads);
  open3d::geometry::PointCloud source(moving);
  open3d::geometry::PointCloud target(fixedPoints);
  target.normals_ = fixedNormals;
  // Open3D stops when both relative fitness and relative RMSE change by less than these.
  const open3d::pipelines::registration::ICPConvergenceCriteria criteria(1e-6, 1e-6, maximumIterations);
  const auto result = open3d::pipelines::registration::RegistrationICP(
    source, target, maximumCorrespondenceDistance, Eigen::Matrix4d::Identity(),
    open3d::pipelines::registration::TransformationEstimationPointToPlane(), criteria);
  return result.transformation_;
}
} // namespace benchicp
