#include "PivotCalibration.h"

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <limits>
#include <cmath>
#include <random>
#include <unordered_map>
#include <sstream>
#include <stdexcept>

namespace lapnav
{
namespace calibration
{
namespace
{
struct LinearFit
{
  Eigen::Vector3d Tip = Eigen::Vector3d::Zero();
  Eigen::Vector3d Pivot = Eigen::Vector3d::Zero();
  double Condition = 0.0;
};

// Solves the stacked system of the selected poses by SVD, which stays exact
// (to rounding) for noise-free data and reports how well posed it was.
LinearFit SolveLinear(const std::vector<Eigen::Matrix4d>& poses, const std::vector<std::size_t>& use)
{
  const Eigen::Index rows = static_cast<Eigen::Index>(3 * use.size());
  Eigen::MatrixXd a(rows, 6);
  Eigen::VectorXd b(rows);
  for (std::size_t k = 0; k < use.size(); ++k)
  {
    const Eigen::Matrix4d& m = poses[use[k]];
    const Eigen::Index r = static_cast<Eigen::Index>(3 * k);
    a.block<3, 3>(r, 0) = m.topLeftCorner<3, 3>();
    a.block<3, 3>(r, 3) = -Eigen::Matrix3d::Identity();
    b.segment<3>(r) = -m.topRightCorner<3, 1>();
  }
  // QR for the solution (exact to rounding without noise); the condition
  // number from the singular values of the small normal matrix, cond(A) = sqrt(cond(A^T A)).
  const Eigen::VectorXd x = a.colPivHouseholderQr().solve(b);
  LinearFit fit;
  fit.Tip = x.head<3>();
  fit.Pivot = x.tail<3>();
  const Eigen::Matrix<double, 6, 6> normal = a.transpose() * a;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(normal);
  const Eigen::Matrix<double, 6, 1> s = svd.singularValues();
  fit.Condition = s(5) > 0.0 ? std::sqrt(s(0) / s(5)) : std::numeric_limits<double>::infinity();
  return fit;
}

double TipDistance(const Eigen::Matrix4d& m, const Eigen::Vector3d& tip, const Eigen::Vector3d& pivot)
{
  return (m.topLeftCorner<3, 3>() * tip + m.topRightCorner<3, 1>() - pivot).norm();
}

std::vector<std::size_t> Within(const std::vector<Eigen::Matrix4d>& poses, const std::vector<std::size_t>& candidates,
  const LinearFit& fit, double threshold, double& spread)
{
  std::vector<std::size_t> inliers;
  spread = 0.0;
  for (std::size_t i : candidates)
  {
    const double d = TipDistance(poses[i], fit.Tip, fit.Pivot);
    if (d <= threshold)
    {
      inliers.push_back(i);
      spread += d * d;
    }
  }
  return inliers;
}

// The largest set of poses among `candidates` whose tips meet at one pivot
// within the inlier threshold, found from random three-pose samples.
std::vector<std::size_t> RansacConsensus(const std::vector<Eigen::Matrix4d>& poses,
  const std::vector<std::size_t>& candidates, const PivotOptions& options)
{
  std::mt19937 random(options.RansacSeed);
  const std::size_t n = candidates.size();
  std::vector<std::size_t> best;
  if (n < 3)
  {
    return best;
  }
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  double bestSpread = std::numeric_limits<double>::infinity();
  // Two poses determine the six unknowns when their relative rotation is
  // large enough; a third keeps the minimal solve away from near-degenerate pairs.
  for (int it = 0; it < options.RansacIterations; ++it)
  {
    std::vector<std::size_t> sample = { candidates[pick(random)], candidates[pick(random)], candidates[pick(random)] };
    if (sample[0] == sample[1] || sample[1] == sample[2] || sample[0] == sample[2])
    {
      continue;
    }
    std::vector<Eigen::Matrix4d> sampled = { poses[sample[0]], poses[sample[1]], poses[sample[2]] };
    if (RotationRangeDegrees(sampled) < std::min(5.0, options.MinimumRotationDegrees))
    {
      continue;
    }
    const LinearFit fit = SolveLinear(poses, sample);
    double spread = 0.0;
    std::vector<std::size_t> inliers = Within(poses, candidates, fit, options.RansacInlierThreshold, spread);
    if (inliers.size() < std::max<std::size_t>(3, best.size() / 2))
    {
      continue;
    }
    // Local optimisation (Chum, Matas and Kittler, DAGM 2003): a minimal
    // sample's tip is noisy, so refit on its inliers while the set grows.
    for (int refine = 0; refine < 5 && inliers.size() >= 3; ++refine)
    {
      double refinedSpread = 0.0;
      std::vector<std::size_t> refined =
        Within(poses, candidates, SolveLinear(poses, inliers), options.RansacInlierThreshold, refinedSpread);
      if (refined.size() <= inliers.size())
      {
        break;
      }
      inliers.swap(refined);
      spread = refinedSpread;
    }
    if (inliers.size() > best.size() || (inliers.size() == best.size() && spread < bestSpread))
    {
      best = inliers;
      bestSpread = spread;
    }
  }
  if (best.size() < 3)
  {
    return best;
  }
  // One refit and re-selection with the consensus solution, so that inliers
  // the minimal sample just missed join.
  const LinearFit refit = SolveLinear(poses, best);
  std::vector<std::size_t> again;
  for (std::size_t i : candidates)
  {
    if (TipDistance(poses[i], refit.Tip, refit.Pivot) <= options.RansacInlierThreshold)
    {
      again.push_back(i);
    }
  }
  return again.size() >= best.size() ? again : best;
}

// Greedy clustering of tip positions: the position with the most others
// within `radius` seeds a cluster of everything within `radius` of its
// neighbours' mean; repeated `count` times on what is left. A hash grid of
// cells `radius` wide keeps it near linear in the number of poses.
std::vector<std::vector<std::size_t>> ClusterTips(const std::vector<Eigen::Vector3d>& tips, int count, double radius)
{
  auto key = [radius](const Eigen::Vector3d& p, int dx, int dy, int dz) {
    const long long x = static_cast<long long>(std::floor(p.x() / radius)) + dx;
    const long long y = static_cast<long long>(std::floor(p.y() / radius)) + dy;
    const long long z = static_cast<long long>(std::floor(p.z() / radius)) + dz;
    return (x * 73856093LL) ^ (y * 19349663LL) ^ (z * 83492791LL);
  };
  std::unordered_map<long long, std::vector<std::size_t>> grid;
  for (std::size_t i = 0; i < tips.size(); ++i)
  {
    grid[key(tips[i], 0, 0, 0)].push_back(i);
  }
  std::vector<bool> taken(tips.size(), false);
  auto neighbours = [&](const Eigen::Vector3d& centre) {
    std::vector<std::size_t> found;
    for (int dx = -1; dx <= 1; ++dx)
    {
      for (int dy = -1; dy <= 1; ++dy)
      {
        for (int dz = -1; dz <= 1; ++dz)
        {
          const auto cell = grid.find(key(centre, dx, dy, dz));
          if (cell == grid.end())
          {
            continue;
          }
          for (std::size_t j : cell->second)
          {
            if (!taken[j] && (tips[j] - centre).norm() <= radius)
            {
              found.push_back(j);
            }
          }
        }
      }
    }
    std::sort(found.begin(), found.end());
    found.erase(std::unique(found.begin(), found.end()), found.end());
    return found;
  };
  std::vector<std::vector<std::size_t>> clusters;
  for (int k = 0; k < count; ++k)
  {
    std::size_t bestSeed = tips.size();
    std::size_t bestCount = 0;
    for (std::size_t i = 0; i < tips.size(); ++i)
    {
      if (!taken[i])
      {
        const std::size_t c = neighbours(tips[i]).size();
        if (c > bestCount)
        {
          bestCount = c;
          bestSeed = i;
        }
      }
    }
    if (bestSeed == tips.size())
    {
      break;
    }
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    const std::vector<std::size_t> seedNeighbours = neighbours(tips[bestSeed]);
    for (std::size_t j : seedNeighbours)
    {
      centre += tips[j];
    }
    centre /= static_cast<double>(seedNeighbours.size());
    std::vector<std::size_t> members = neighbours(centre);
    if (members.size() < seedNeighbours.size())
    {
      members = seedNeighbours;
    }
    for (std::size_t j : members)
    {
      taken[j] = true;
    }
    clusters.push_back(members);
  }
  return clusters;
}

// Joint least squares of one tip and one pivot per group.
Eigen::VectorXd SolveJoint(const std::vector<Eigen::Matrix4d>& poses, const std::vector<std::vector<std::size_t>>& groups)
{
  std::size_t rows = 0;
  for (const auto& g : groups)
  {
    rows += 3 * g.size();
  }
  const Eigen::Index unknowns = 3 + 3 * static_cast<Eigen::Index>(groups.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(rows), unknowns);
  Eigen::VectorXd b(static_cast<Eigen::Index>(rows));
  Eigen::Index row = 0;
  for (std::size_t k = 0; k < groups.size(); ++k)
  {
    for (std::size_t i : groups[k])
    {
      a.block<3, 3>(row, 0) = poses[i].topLeftCorner<3, 3>();
      a.block<3, 3>(row, 3 + 3 * static_cast<Eigen::Index>(k)) = -Eigen::Matrix3d::Identity();
      b.segment<3>(row) = -poses[i].topRightCorner<3, 1>();
      row += 3;
    }
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  const Eigen::VectorXd x = qr.solve(b);
  if (!x.allFinite() || qr.rank() < unknowns)
  {
    throw std::runtime_error("multiple-pivot calibration is degenerate");
  }
  return x;
}

std::string Number(double v)
{
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << v;
  return s.str();
}
} // namespace

PivotMethod PivotMethodFromString(const std::string& name)
{
  if (name == "lsq" || name == "least-squares" || name == "algebraic")
  {
    return PivotMethod::LeastSquares;
  }
  if (name == "ransac")
  {
    return PivotMethod::Ransac;
  }
  throw std::invalid_argument("unknown pivot method '" + name + "' (expected lsq or ransac)");
}

std::string PivotMethodToString(PivotMethod method)
{
  return method == PivotMethod::Ransac ? "ransac" : "lsq";
}

void CheckRigid(const Eigen::Matrix4d& m, const std::string& what)
{
  if (!m.allFinite())
  {
    throw std::invalid_argument(what + " has a NaN or infinite element");
  }
  if (std::abs(m(3, 0)) > 1e-9 || std::abs(m(3, 1)) > 1e-9 || std::abs(m(3, 2)) > 1e-9 || std::abs(m(3, 3) - 1.0) > 1e-9)
  {
    throw std::invalid_argument(what + " does not end with the row 0 0 0 1");
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double orthogonality = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality > 1e-3 || r.determinant() < 0.0)
  {
    throw std::invalid_argument(what + " is not rigid (rotation part not orthonormal and right-handed, deviation " +
      Number(orthogonality) + ")");
  }
}

double RotationRangeDegrees(const std::vector<Eigen::Matrix4d>& poses)
{
  constexpr std::size_t limit = 2000;
  std::vector<Eigen::Quaterniond> q;
  const std::size_t n = poses.size();
  const std::size_t step = n > limit ? (n + limit - 1) / limit : 1;
  for (std::size_t i = 0; i < n; i += step)
  {
    q.emplace_back(Eigen::Matrix3d(poses[i].topLeftCorner<3, 3>()));
    q.back().normalize();
  }
  double smallestDot = 1.0;
  for (std::size_t i = 0; i < q.size(); ++i)
  {
    for (std::size_t j = i + 1; j < q.size(); ++j)
    {
      smallestDot = std::min(smallestDot, std::abs(q[i].dot(q[j])));
    }
  }
  return 2.0 * std::acos(std::min(1.0, smallestDot)) * 180.0 / M_PI;
}

PivotResult CalibratePivot(const std::vector<Eigen::Matrix4d>& poses, const PivotOptions& options)
{
  const std::size_t n = poses.size();
  if (n < 3)
  {
    throw std::invalid_argument("pivot calibration needs at least 3 poses, got " + std::to_string(n));
  }
  for (std::size_t i = 0; i < n; ++i)
  {
    CheckRigid(poses[i], "pose " + std::to_string(i));
  }
  if (!(options.MinimumRotationDegrees >= 0.0) || !(options.RansacInlierThreshold > 0.0) ||
    options.RansacIterations < 1 || !(options.RansacMinimumInlierFraction >= 0.0 && options.RansacMinimumInlierFraction <= 1.0))
  {
    throw std::invalid_argument("pivot options out of range (minimum rotation >= 0, inlier threshold > 0 mm, "
                                "iterations >= 1, inlier fraction in [0, 1])");
  }

  std::vector<std::size_t> used(n);
  for (std::size_t i = 0; i < n; ++i)
  {
    used[i] = i;
  }
  auto refuseLowRotation = [&](const std::vector<Eigen::Matrix4d>& set) {
    const double range = RotationRangeDegrees(set);
    if (range < options.MinimumRotationDegrees)
    {
      throw std::invalid_argument("rotation range " + Number(range) + " degrees is below the " +
        Number(options.MinimumRotationDegrees) + " degrees needed for pivot calibration: pivot the tool further");
    }
    return range;
  };
  double range = refuseLowRotation(poses);

  if (options.Method == PivotMethod::Ransac)
  {
    std::vector<std::size_t> best = RansacConsensus(poses, used, options);
    const double needed = options.RansacMinimumInlierFraction * static_cast<double>(n);
    if (best.size() < 3 || static_cast<double>(best.size()) < needed)
    {
      throw std::runtime_error("RANSAC pivot calibration found no consensus: at most " + std::to_string(best.size()) +
        " of " + std::to_string(n) + " poses within " + Number(options.RansacInlierThreshold) +
        " mm of a common pivot (a larger --threshold, or a recording of one pivot only?)");
    }
    used = best;
    std::vector<Eigen::Matrix4d> inlierPoses;
    for (std::size_t i : used)
    {
      inlierPoses.push_back(poses[i]);
    }
    range = refuseLowRotation(inlierPoses);
  }

  const LinearFit fit = SolveLinear(poses, used);
  PivotResult result;
  result.TipOffset = fit.Tip;
  result.PivotPoint = fit.Pivot;
  result.ConditionNumber = fit.Condition;
  result.RotationRangeDegrees = range;
  result.Inliers.assign(n, false);
  result.Distances.resize(n);
  for (std::size_t i = 0; i < n; ++i)
  {
    result.Distances[i] = TipDistance(poses[i], fit.Tip, fit.Pivot);
  }
  double sum = 0.0;
  for (std::size_t i : used)
  {
    result.Inliers[i] = true;
    sum += result.Distances[i] * result.Distances[i];
    result.MaximumDistance = std::max(result.MaximumDistance, result.Distances[i]);
  }
  result.InlierCount = used.size();
  result.RmsDistance = std::sqrt(sum / static_cast<double>(used.size()));
  result.RmsPerCoordinate = std::sqrt(sum / (3.0 * static_cast<double>(used.size())));
  if (!result.TipOffset.allFinite() || !std::isfinite(fit.Condition) || fit.Condition > 1e12)
  {
    throw std::runtime_error("pivot calibration is degenerate (condition number " + Number(fit.Condition) + ")");
  }
  return result;
}

MultiplePivotResult CalibrateMultiplePivots(const std::vector<Eigen::Matrix4d>& poses, int pivotCount,
  const PivotOptions& options, std::size_t minimumPosesPerPivot)
{
  const std::size_t n = poses.size();
  if (pivotCount < 1 || pivotCount > 1000)
  {
    throw std::invalid_argument("number of pivots " + std::to_string(pivotCount) + " is out of range (1 to 1000)");
  }
  if (n < 3)
  {
    throw std::invalid_argument("pivot calibration needs at least 3 poses, got " + std::to_string(n));
  }
  for (std::size_t i = 0; i < n; ++i)
  {
    CheckRigid(poses[i], "pose " + std::to_string(i));
  }
  minimumPosesPerPivot = std::max<std::size_t>(minimumPosesPerPivot, 3);
  std::vector<std::size_t> remaining(n);
  for (std::size_t i = 0; i < n; ++i)
  {
    remaining[i] = i;
  }
  std::vector<std::vector<std::size_t>> groups;
  for (int k = 0; k < pivotCount; ++k)
  {
    PivotOptions local = options;
    local.RansacSeed = options.RansacSeed + static_cast<unsigned>(k);
    std::vector<std::size_t> inliers = RansacConsensus(poses, remaining, local);
    if (inliers.size() < minimumPosesPerPivot && k > 0)
    {
      break; // the clustering below looks for the rest with the better tip
    }
    if (inliers.size() < minimumPosesPerPivot)
    {
      throw std::runtime_error("found " + std::to_string(k) + " of the " + std::to_string(pivotCount) +
        " pivots asked for: the next has only " + std::to_string(inliers.size()) + " poses within " +
        Number(options.RansacInlierThreshold) + " mm (at least " + std::to_string(minimumPosesPerPivot) + " needed)");
    }
    std::vector<bool> taken(n, false);
    for (std::size_t i : inliers)
    {
      taken[i] = true;
    }
    std::vector<std::size_t> rest;
    for (std::size_t i : remaining)
    {
      if (!taken[i])
      {
        rest.push_back(i);
      }
    }
    remaining.swap(rest);
    groups.push_back(std::move(inliers));
  }
  std::vector<Eigen::Matrix4d> assigned;
  for (const auto& g : groups)
  {
    for (std::size_t i : g)
    {
      assigned.push_back(poses[i]);
    }
  }

  // The sequential RANSAC groups give a first tip; then the tip positions
  // R_i t + p_i are clustered into divots and the tip refitted to all of
  // them until the assignment settles, so that a group a poor early tip
  // estimate gathered cannot stay.
  Eigen::VectorXd x = SolveJoint(poses, groups);
  for (int iteration = 0; iteration < 20; ++iteration)
  {
    std::vector<Eigen::Vector3d> tips(n);
    for (std::size_t i = 0; i < n; ++i)
    {
      tips[i] = poses[i].topLeftCorner<3, 3>() * x.head<3>() + poses[i].topRightCorner<3, 1>();
    }
    std::vector<std::vector<std::size_t>> clusters = ClusterTips(tips, pivotCount, options.RansacInlierThreshold);
    for (std::size_t k = 0; k < static_cast<std::size_t>(pivotCount); ++k)
    {
      if (k >= clusters.size() || clusters[k].size() < minimumPosesPerPivot)
      {
        throw std::runtime_error("found " + std::to_string(k) + " of the " + std::to_string(pivotCount) +
          " pivots asked for: the next has only " + std::to_string(k < clusters.size() ? clusters[k].size() : 0) +
          " poses within " + Number(options.RansacInlierThreshold) + " mm (at least " +
          std::to_string(minimumPosesPerPivot) + " needed)");
      }
      std::sort(clusters[k].begin(), clusters[k].end());
    }
    const bool settled = clusters == groups;
    groups.swap(clusters);
    x = SolveJoint(poses, groups);
    if (settled)
    {
      break;
    }
  }
  assigned.clear();
  for (const auto& g : groups)
  {
    for (std::size_t i : g)
    {
      assigned.push_back(poses[i]);
    }
  }
  const double range = RotationRangeDegrees(assigned);
  if (range < options.MinimumRotationDegrees)
  {
    throw std::invalid_argument("rotation range " + Number(range) + " degrees is below the " +
      Number(options.MinimumRotationDegrees) + " degrees needed for pivot calibration: pivot the tool further");
  }
  MultiplePivotResult result;
  result.TipOffset = x.head<3>();
  result.RotationRangeDegrees = range;
  result.Assignment.assign(n, -1);
  result.Distances.assign(n, std::numeric_limits<double>::infinity());
  double sum = 0.0;
  for (std::size_t k = 0; k < groups.size(); ++k)
  {
    result.PivotPoints.push_back(x.segment<3>(3 + 3 * static_cast<Eigen::Index>(k)));
    double groupSum = 0.0;
    std::vector<Eigen::Matrix4d> groupPoses;
    for (std::size_t i : groups[k])
    {
      result.Assignment[i] = static_cast<int>(k);
      const double d = TipDistance(poses[i], result.TipOffset, result.PivotPoints.back());
      groupSum += d * d;
      groupPoses.push_back(poses[i]);
    }
    sum += groupSum;
    result.PosesPerPivot.push_back(groups[k].size());
    result.RmsDistancePerPivot.push_back(std::sqrt(groupSum / static_cast<double>(groups[k].size())));
    result.RotationRangePerPivot.push_back(RotationRangeDegrees(groupPoses));
  }
  for (std::size_t i = 0; i < n; ++i)
  {
    if (result.Assignment[i] >= 0)
    {
      result.Distances[i] = TipDistance(poses[i], result.TipOffset, result.PivotPoints[static_cast<std::size_t>(result.Assignment[i])]);
      continue;
    }
    for (const Eigen::Vector3d& p : result.PivotPoints)
    {
      result.Distances[i] = std::min(result.Distances[i], TipDistance(poses[i], result.TipOffset, p));
    }
  }
  result.RmsDistance = std::sqrt(sum / static_cast<double>(assigned.size()));
  result.RmsPerCoordinate = result.RmsDistance / std::sqrt(3.0);
  return result;
}
} // namespace calibration
} // namespace lapnav
