#include "PairedPointRegistration.h"

#include "FiducialErrors.h"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace lapnav::registration
{

namespace
{
// Sweep along x: only points within the tolerance in x can be duplicates, so
// this stays O(N log N) for the large point sets ICP hands over.
void RequireNoDuplicates(const Points& points, const std::vector<double>& weights, double tolerance, const std::string& what)
{
  std::vector<int> order;
  order.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i)
  {
    if (weights[i] > 0.0)
    {
      order.push_back(static_cast<int>(i));
    }
  }
  std::sort(order.begin(), order.end(), [&](int a, int b) { return points[a].x() < points[b].x(); });
  for (size_t i = 0; i < order.size(); ++i)
  {
    for (size_t j = i + 1; j < order.size() && points[order[j]].x() - points[order[i]].x() <= tolerance; ++j)
    {
      if ((points[order[j]] - points[order[i]]).norm() <= tolerance)
      {
        const int a = std::min(order[i], order[j]);
        const int b = std::max(order[i], order[j]);
        throw std::invalid_argument("paired-point registration: " + what + " points " + std::to_string(a) + " and " +
                                    std::to_string(b) + " are duplicate (closer than " + std::to_string(tolerance) +
                                    " mm)");
      }
    }
  }
}

struct WeightedFrame
{
  Eigen::Vector3d centroid;
  double meanSquaredSpread; ///< (1/W) sum w |p - centroid|^2
};

WeightedFrame Centre(const Points& points, const std::vector<double>& weights, double totalWeight)
{
  WeightedFrame frame{ Eigen::Vector3d::Zero(), 0.0 };
  for (size_t i = 0; i < points.size(); ++i)
  {
    frame.centroid += weights[i] * points[i];
  }
  frame.centroid /= totalWeight;
  for (size_t i = 0; i < points.size(); ++i)
  {
    frame.meanSquaredSpread += weights[i] * (points[i] - frame.centroid).squaredNorm();
  }
  frame.meanSquaredSpread /= totalWeight;
  return frame;
}

void RequireNotCollinear(const Points& points, const std::vector<double>& weights, const Eigen::Vector3d& centroid,
                         double tolerance, const std::string& what)
{
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < points.size(); ++i)
  {
    const Eigen::Vector3d d = points[i] - centroid;
    scatter += weights[i] * d * d.transpose();
  }
  // Singular values of the centred coordinates are the square roots of the scatter's eigenvalues.
  const Eigen::Vector3d singular = Eigen::JacobiSVD<Eigen::Matrix3d>(scatter).singularValues().cwiseMax(0.0).cwiseSqrt();
  if (!(singular[0] > 0.0) || singular[1] < tolerance * singular[0])
  {
    throw std::invalid_argument("paired-point registration: the " + what +
                                " points are (nearly) collinear: second-to-first singular value ratio " +
                                std::to_string(singular[0] > 0.0 ? singular[1] / singular[0] : 0.0) + " is below " +
                                std::to_string(tolerance));
  }
}
} // namespace

PairedPointResult RegisterPairedPoints(const Points& fixed, const Points& moving, const PairedPointOptions& options)
{
  const size_t n = moving.size();
  if (fixed.size() != n)
  {
    throw std::invalid_argument("paired-point registration: point counts differ (" + std::to_string(fixed.size()) +
                                " fixed, " + std::to_string(n) + " moving)");
  }
  if (n < 3)
  {
    throw std::invalid_argument("paired-point registration: fewer than three point pairs (" + std::to_string(n) + ")");
  }
  RequireFinite(fixed, "paired-point registration: fixed");
  RequireFinite(moving, "paired-point registration: moving");

  std::vector<double> weights = options.weights;
  if (weights.empty())
  {
    weights.assign(n, 1.0);
  }
  if (weights.size() != n)
  {
    throw std::invalid_argument("paired-point registration: " + std::to_string(weights.size()) + " weights for " +
                                std::to_string(n) + " point pairs");
  }
  size_t positive = 0;
  for (size_t i = 0; i < n; ++i)
  {
    if (!std::isfinite(weights[i]) || weights[i] < 0.0)
    {
      throw std::invalid_argument("paired-point registration: weight " + std::to_string(i) +
                                  " is negative, NaN or infinite");
    }
    positive += weights[i] > 0.0 ? 1 : 0;
  }
  if (positive < 3)
  {
    throw std::invalid_argument("paired-point registration: fewer than three point pairs with a positive weight (" +
                                std::to_string(positive) + ")");
  }
  const double totalWeight = std::accumulate(weights.begin(), weights.end(), 0.0);

  RequireNoDuplicates(moving, weights, options.duplicateTolerance, "moving");
  RequireNoDuplicates(fixed, weights, options.duplicateTolerance, "fixed");
  const WeightedFrame movingFrame = Centre(moving, weights, totalWeight);
  const WeightedFrame fixedFrame = Centre(fixed, weights, totalWeight);
  RequireNotCollinear(moving, weights, movingFrame.centroid, options.collinearityTolerance, "moving");
  RequireNotCollinear(fixed, weights, fixedFrame.centroid, options.collinearityTolerance, "fixed");

  // Cross-covariance Sigma = (1/W) sum w (f - mu_f)(m - mu_m)^T = U D V^T (Umeyama eq. 38).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i)
  {
    covariance += weights[i] * (fixed[i] - fixedFrame.centroid) * (moving[i] - movingFrame.centroid).transpose();
  }
  covariance /= totalWeight;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // S = diag(1, 1, det(U) det(V)) turns the best orthogonal matrix into the best rotation:
  // without it coplanar or noisy configurations can come out mirrored (Umeyama eq. 39-40).
  Eigen::Vector3d s(1.0, 1.0, 1.0);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0)
  {
    s[2] = -1.0;
  }
  const Eigen::Matrix3d rotation = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
  double scale = 1.0;
  if (options.similarity)
  {
    scale = svd.singularValues().dot(s) / movingFrame.meanSquaredSpread; // Umeyama eq. 42
  }
  const Eigen::Vector3d translation = fixedFrame.centroid - scale * rotation * movingFrame.centroid;

  PairedPointResult result;
  result.transform = ComposeTransform(rotation, translation, scale);
  result.scale = scale;
  result.residuals.resize(n);
  result.residualLengths.resize(n);
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i)
  {
    result.residuals[i] = fixed[i] - TransformPoint(result.transform, moving[i]);
    result.residualLengths[i] = result.residuals[i].norm();
    sum += weights[i] * result.residuals[i].squaredNorm();
  }
  result.fre = std::sqrt(sum / totalWeight);
  return result;
}

LeaveOneOutResult LeaveOneOut(const Points& fixed, const Points& moving, const PairedPointOptions& options,
                              const LeaveOneOutOptions& leaveOneOutOptions)
{
  // Validates everything once with all pairs, so errors name the real problem.
  RegisterPairedPoints(fixed, moving, options);
  const size_t n = moving.size();
  if (n < 4)
  {
    throw std::invalid_argument("leave-one-out: needs at least four point pairs (" + std::to_string(n) + ")");
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  LeaveOneOutResult result;
  result.errors.assign(n, nan);
  result.errorVectors.assign(n, Eigen::Vector3d::Constant(nan));
  result.freWithout.assign(n, nan);
  result.expectedErrors.assign(n, nan);
  for (size_t left = 0; left < n; ++left)
  {
    Points f;
    Points m;
    PairedPointOptions reduced = options;
    reduced.weights.clear();
    for (size_t i = 0; i < n; ++i)
    {
      if (i != left)
      {
        f.push_back(fixed[i]);
        m.push_back(moving[i]);
        if (!options.weights.empty())
        {
          reduced.weights.push_back(options.weights[i]);
        }
      }
    }
    try
    {
      const PairedPointResult without = RegisterPairedPoints(f, m, reduced);
      result.errorVectors[left] = fixed[left] - TransformPoint(without.transform, moving[left]);
      result.errors[left] = result.errorVectors[left].norm();
      result.freWithout[left] = without.fre;
      const double fle = EstimateFleFromFre(m.size(), without.fre);
      result.expectedErrors[left] = std::sqrt(fle * fle + ExpectedTreSquared(m, moving[left], fle));
    }
    catch (const std::invalid_argument&)
    {
      // The others alone are degenerate: this pair cannot be checked against them.
    }
  }
  std::vector<double> finite;
  for (double e : result.errors)
  {
    if (std::isfinite(e))
    {
      finite.push_back(e);
    }
  }
  if (finite.empty())
  {
    return result;
  }
  std::sort(finite.begin(), finite.end());
  const size_t m = finite.size();
  result.medianError = (m % 2 == 1) ? finite[m / 2] : 0.5 * (finite[m / 2 - 1] + finite[m / 2]);
  // Leaving out a displaced pair leaves the others consistent, while leaving out
  // a good one keeps the displaced pair in and spoils every fit: so the suspect
  // is chosen by the others' FRE, not by its own error, which the bad pair inflates everywhere.
  int candidate = -1;
  for (size_t i = 0; i < n; ++i)
  {
    if (std::isfinite(result.errors[i]) && (candidate < 0 || result.freWithout[i] < result.freWithout[candidate]))
    {
      candidate = static_cast<int>(i);
    }
  }
  if (candidate >= 0 && result.errors[candidate] > leaveOneOutOptions.ratioToExpected * result.expectedErrors[candidate] &&
      result.errors[candidate] > leaveOneOutOptions.minimumError)
  {
    result.suspect = candidate;
  }
  return result;
}

} // namespace lapnav::registration
