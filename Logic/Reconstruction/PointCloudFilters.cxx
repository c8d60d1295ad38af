#include "PointCloudFilters.h"

#include "ClosestPointLocators.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace lapnav
{
namespace reconstruction
{
void RequireValidCloud(const ColouredPoints& cloud, const std::string& what)
{
  if (!cloud.PointColours.empty() && cloud.PointColours.size() != cloud.Positions.size())
  {
    throw std::invalid_argument(what + " has " + std::to_string(cloud.PointColours.size()) + " colours for " +
      std::to_string(cloud.Positions.size()) + " points");
  }
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    if (!cloud.Positions[i].allFinite())
    {
      throw std::invalid_argument(what + " point " + std::to_string(i) + " is NaN or infinite");
    }
  }
}

ColouredPoints ToCloud(const StereoPatch& patch)
{
  return { patch.PointsInCamera, patch.PointColours };
}

Eigen::Matrix4d CameraToTracker(const Eigen::Matrix4d& markerToTracker, const Eigen::Matrix4d& cameraToMarker)
{
  return markerToTracker * cameraToMarker;
}

ColouredPoints TransformCloud(const ColouredPoints& cloud, const Eigen::Matrix4d& transform)
{
  RequireValidCloud(cloud, "cloud");
  const Eigen::Matrix3d r = transform.topLeftCorner<3, 3>();
  if (!transform.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-4 ||
    std::abs(r.determinant() - 1.0) > 1e-4 || (transform.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
  {
    throw std::invalid_argument("the camera pose is not a rigid transform");
  }
  ColouredPoints out;
  out.PointColours = cloud.PointColours;
  out.Positions.reserve(cloud.Positions.size());
  for (const Eigen::Vector3d& p : cloud.Positions)
  {
    out.Positions.push_back(r * p + transform.topRightCorner<3, 1>());
  }
  return out;
}

ColouredPoints Composite(const std::vector<ColouredPoints>& clouds)
{
  ColouredPoints out;
  bool allColoured = true;
  for (const ColouredPoints& c : clouds)
  {
    RequireValidCloud(c, "patch");
    allColoured = allColoured && (c.PointColours.size() == c.Positions.size());
  }
  for (const ColouredPoints& c : clouds)
  {
    out.Positions.insert(out.Positions.end(), c.Positions.begin(), c.Positions.end());
    if (allColoured)
    {
      out.PointColours.insert(out.PointColours.end(), c.PointColours.begin(), c.PointColours.end());
    }
  }
  return out;
}

ColouredPoints VoxelGridFilter(const ColouredPoints& cloud, double voxelSize)
{
  RequireValidCloud(cloud, "cloud");
  if (!(voxelSize > 0.0) || !std::isfinite(voxelSize))
  {
    throw std::invalid_argument("voxel size must be > 0 mm, not " + std::to_string(voxelSize));
  }
  if (cloud.Positions.empty())
  {
    return cloud;
  }
  Eigen::Vector3d lo = cloud.Positions.front();
  Eigen::Vector3d hi = lo;
  for (const Eigen::Vector3d& p : cloud.Positions)
  {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d cells = ((hi - lo) / voxelSize).array().floor() + 1.0;
  if (cells.x() * cells.y() * cells.z() > 4.0e18)
  {
    throw std::invalid_argument("voxel size " + std::to_string(voxelSize) + " mm is too small for a cloud " +
      std::to_string((hi - lo).maxCoeff()) + " mm across");
  }
  const auto nx = static_cast<std::uint64_t>(cells.x());
  const auto ny = static_cast<std::uint64_t>(cells.y());
  struct Sum
  {
    Eigen::Vector3d Position = Eigen::Vector3d::Zero();
    Eigen::Vector3d Colour = Eigen::Vector3d::Zero();
    int Count = 0;
    std::size_t Order = 0;
  };
  std::unordered_map<std::uint64_t, Sum> voxels;
  voxels.reserve(cloud.Positions.size() / 2 + 1);
  const bool coloured = !cloud.PointColours.empty();
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    const Eigen::Vector3d q = ((cloud.Positions[i] - lo) / voxelSize).array().floor();
    const std::uint64_t key = static_cast<std::uint64_t>(q.x()) +
      nx * (static_cast<std::uint64_t>(q.y()) + ny * static_cast<std::uint64_t>(q.z()));
    Sum& s = voxels[key];
    if (s.Count == 0)
    {
      s.Order = i;
    }
    s.Position += cloud.Positions[i];
    if (coloured)
    {
      s.Colour += Eigen::Vector3d(cloud.PointColours[i][0], cloud.PointColours[i][1], cloud.PointColours[i][2]);
    }
    ++s.Count;
  }
  // Output in the order voxels were first met, so the result does not depend
  // on the hash table's layout.
  std::vector<const Sum*> ordered;
  ordered.reserve(voxels.size());
  for (const auto& entry : voxels)
  {
    ordered.push_back(&entry.second);
  }
  std::sort(ordered.begin(), ordered.end(), [](const Sum* a, const Sum* b) { return a->Order < b->Order; });
  ColouredPoints out;
  out.Positions.reserve(ordered.size());
  for (const Sum* s : ordered)
  {
    out.Positions.push_back(s->Position / s->Count);
    if (coloured)
    {
      const Eigen::Vector3d c = s->Colour / s->Count;
      out.PointColours.push_back({ static_cast<std::uint8_t>(std::lround(c.x())),
        static_cast<std::uint8_t>(std::lround(c.y())), static_cast<std::uint8_t>(std::lround(c.z())) });
    }
  }
  return out;
}

ColouredPoints RemoveStatisticalOutliers(
  const ColouredPoints& cloud, const OutlierOptions& options, std::vector<unsigned char>* kept)
{
  RequireValidCloud(cloud, "cloud");
  if (options.Neighbours < 1 || options.Neighbours > 1000)
  {
    throw std::invalid_argument("outlier removal needs 1 to 1000 neighbours, not " +
      std::to_string(options.Neighbours));
  }
  if (!(options.StandardDeviations >= 0.0) || !std::isfinite(options.StandardDeviations))
  {
    throw std::invalid_argument("outlier removal needs a finite number of standard deviations >= 0");
  }
  const std::size_t n = cloud.Positions.size();
  if (kept)
  {
    kept->assign(n, 1);
  }
  if (n <= static_cast<std::size_t>(options.Neighbours))
  {
    return cloud;
  }
  const registration::PointLocator locator(cloud.Positions);
  std::vector<double> meanDistance(n, 0.0);
  std::vector<double> squared;
  for (std::size_t i = 0; i < n; ++i)
  {
    // The point itself comes first at distance 0.
    locator.Nearest(cloud.Positions[i], options.Neighbours + 1, &squared);
    double sum = 0.0;
    for (std::size_t j = 1; j < squared.size(); ++j)
    {
      sum += std::sqrt(squared[j]);
    }
    meanDistance[i] = squared.size() > 1 ? sum / static_cast<double>(squared.size() - 1) : 0.0;
  }
  double mean = 0.0;
  for (double d : meanDistance)
  {
    mean += d;
  }
  mean /= static_cast<double>(n);
  double variance = 0.0;
  for (double d : meanDistance)
  {
    variance += (d - mean) * (d - mean);
  }
  const double sigma = std::sqrt(variance / static_cast<double>(n - 1));
  const double limit = mean + options.StandardDeviations * sigma;
  ColouredPoints out;
  for (std::size_t i = 0; i < n; ++i)
  {
    const bool keep = meanDistance[i] <= limit;
    if (kept)
    {
      (*kept)[i] = keep ? 1 : 0;
    }
    if (keep)
    {
      out.Positions.push_back(cloud.Positions[i]);
      if (!cloud.PointColours.empty())
      {
        out.PointColours.push_back(cloud.PointColours[i]);
      }
    }
  }
  return out;
}

ColouredPoints ProjectOntoLocalPlanes(const ColouredPoints& cloud, int neighbours)
{
  RequireValidCloud(cloud, "cloud");
  if (neighbours < 3 || neighbours > 1000)
  {
    throw std::invalid_argument("local-plane smoothing needs 3 to 1000 neighbours, not " + std::to_string(neighbours));
  }
  if (cloud.Positions.size() < static_cast<std::size_t>(neighbours))
  {
    return cloud;
  }
  const registration::PointLocator locator(cloud.Positions);
  ColouredPoints out = cloud;
  std::vector<double> squared;
  for (std::size_t i = 0; i < cloud.Positions.size(); ++i)
  {
    const std::vector<int> near = locator.Nearest(cloud.Positions[i], neighbours, &squared);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int j : near)
    {
      centroid += cloud.Positions[j];
    }
    centroid /= static_cast<double>(near.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (int j : near)
    {
      const Eigen::Vector3d d = cloud.Positions[j] - centroid;
      covariance += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    const Eigen::Vector3d normal = solver.eigenvectors().col(0);
    out.Positions[i] = cloud.Positions[i] - normal * normal.dot(cloud.Positions[i] - centroid);
  }
  return out;
}

ColouredPoints FilterCloud(const ColouredPoints& cloud, const CloudFilterOptions& options)
{
  ColouredPoints out = options.VoxelSize > 0.0 ? VoxelGridFilter(cloud, options.VoxelSize) : cloud;
  if (options.VoxelSize < 0.0)
  {
    throw std::invalid_argument("voxel size must be >= 0 mm (0 skips it), not " + std::to_string(options.VoxelSize));
  }
  if (options.RemoveOutliers)
  {
    out = RemoveStatisticalOutliers(out, options.Outliers);
  }
  if (options.SmoothingNeighbours > 0)
  {
    out = ProjectOntoLocalPlanes(out, options.SmoothingNeighbours);
  }
  return out;
}

std::optional<TimedPose> PoseForFrame(const std::vector<TimedPose>& poses, double frameTime, double tolerance)
{
  if (!std::isfinite(frameTime) || !(tolerance >= 0.0) || !std::isfinite(tolerance))
  {
    throw std::invalid_argument("frame time and tolerance must be finite, tolerance >= 0 (got " +
      std::to_string(frameTime) + ", " + std::to_string(tolerance) + ")");
  }
  const TimedPose* best = nullptr;
  for (const TimedPose& p : poses)
  {
    if (!std::isfinite(p.Time))
    {
      throw std::invalid_argument("a camera pose has a NaN or infinite time stamp");
    }
    if (!best || std::abs(p.Time - frameTime) < std::abs(best->Time - frameTime))
    {
      best = &p;
    }
  }
  if (!best || std::abs(best->Time - frameTime) > tolerance)
  {
    return std::nullopt;
  }
  return *best;
}
} // namespace reconstruction
} // namespace lapnav
