#include "PoseInterpolation.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace lapnav
{
namespace tracking
{
namespace
{
Eigen::Quaterniond RotationOf(const Eigen::Matrix4d& m)
{
  // Tracker matrices are orthonormal only to a few 1e-4; projecting onto the
  // nearest rotation first keeps the quaternion unit.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0)
  {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1.0;
    r = u * svd.matrixV().transpose();
  }
  return Eigen::Quaterniond(r).normalized();
}

void CheckOrder(const std::vector<double>& times, const char* name)
{
  for (std::size_t i = 0; i < times.size(); ++i)
  {
    if (!std::isfinite(times[i]))
    {
      throw std::invalid_argument(std::string("stream ") + name + ": time " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && times[i] < times[i - 1])
    {
      throw std::invalid_argument(std::string("stream ") + name + ": time " + std::to_string(i) + " (" +
        std::to_string(times[i]) + ") is before time " + std::to_string(i - 1) + " (" + std::to_string(times[i - 1]) +
        ")");
    }
  }
}
} // namespace

ToolPose InterpolatePose(const ToolPose& before, const ToolPose& after, double time)
{
  if (!std::isfinite(time) || !std::isfinite(before.Timestamp) || !std::isfinite(after.Timestamp) ||
    !before.Matrix.allFinite() || !after.Matrix.allFinite())
  {
    throw std::invalid_argument("InterpolatePose: a time or matrix element is not finite (" + before.Name + ")");
  }
  const double span = after.Timestamp - before.Timestamp;
  double fraction = span > 0.0 ? (time - before.Timestamp) / span : 0.0;
  fraction = std::clamp(fraction, 0.0, 1.0);
  ToolPose pose;
  pose.Name = before.Name;
  pose.Timestamp = time;
  pose.Valid = before.Valid && after.Valid;
  const Eigen::Quaterniond q0 = RotationOf(before.Matrix);
  const Eigen::Quaterniond q1 = RotationOf(after.Matrix);
  // Eigen's slerp takes the shorter arc (it flips q1 when q0.q1 < 0).
  pose.Matrix.topLeftCorner<3, 3>() = q0.slerp(fraction, q1).toRotationMatrix();
  pose.Matrix.topRightCorner<3, 1>() =
    (1.0 - fraction) * before.Matrix.topRightCorner<3, 1>() + fraction * after.Matrix.topRightCorner<3, 1>();
  return pose;
}

std::optional<ToolPose> PoseAtTime(const std::vector<ToolPose>& samples, double time, const PoseAtTimeOptions& options)
{
  if (!std::isfinite(time))
  {
    throw std::invalid_argument("PoseAtTime: the time is not finite");
  }
  // The last valid sample at or before `time` and the first valid one after it.
  const auto after = std::upper_bound(samples.begin(), samples.end(), time,
    [](double t, const ToolPose& pose) { return t < pose.Timestamp; });
  auto next = after;
  while (next != samples.end() && !next->Valid)
  {
    ++next;
  }
  auto previous = after;
  const ToolPose* before = nullptr;
  while (previous != samples.begin())
  {
    --previous;
    if (previous->Valid)
    {
      before = &*previous;
      break;
    }
  }
  const ToolPose* later = next != samples.end() ? &*next : nullptr;
  // A nanosecond of slack: clocks that add and subtract offsets land a
  // rounding error away from a sample's own time.
  const double tolerance = std::max(options.ExtrapolationTolerance, 1e-9);
  if (before && later && later->Timestamp - before->Timestamp <= options.MaximumGap)
  {
    return InterpolatePose(*before, *later, time);
  }
  if (before && time - before->Timestamp <= tolerance)
  {
    ToolPose pose = *before;
    pose.Timestamp = time;
    return pose;
  }
  if (later && later->Timestamp - time <= tolerance)
  {
    ToolPose pose = *later;
    pose.Timestamp = time;
    return pose;
  }
  return std::nullopt;
}

SynchronizationResult SynchronizeStreams(const std::vector<double>& a, const std::vector<double>& b, double tolerance)
{
  if (!std::isfinite(tolerance) || tolerance < 0.0)
  {
    throw std::invalid_argument("SynchronizeStreams: tolerance " + std::to_string(tolerance) +
      " s is negative or not finite");
  }
  CheckOrder(a, "A");
  CheckOrder(b, "B");
  SynchronizationResult result;
  std::size_t j = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
  {
    // Both streams are sorted, so the nearest B only moves forward.
    while (j + 1 < b.size() && std::abs(b[j + 1] - a[i]) <= std::abs(b[j] - a[i]))
    {
      ++j;
    }
    if (!b.empty() && std::abs(b[j] - a[i]) <= tolerance)
    {
      StreamMatch match;
      match.IndexA = i;
      match.IndexB = j;
      match.Difference = b[j] - a[i];
      result.MaximumDifference = std::max(result.MaximumDifference, std::abs(match.Difference));
      result.Matches.push_back(match);
    }
    else
    {
      ++result.UnmatchedA;
    }
  }
  return result;
}
} // namespace tracking
} // namespace lapnav
