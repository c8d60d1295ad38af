#include "FiducialErrors.h"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>
#include <string>

namespace lapnav::registration
{

double ExpectedFreSquared(std::size_t fiducialCount, double fle)
{
  if (fiducialCount < 3)
  {
    throw std::invalid_argument("ExpectedFreSquared: fewer than three fiducials (" + std::to_string(fiducialCount) + ")");
  }
  return (1.0 - 2.0 / static_cast<double>(fiducialCount)) * fle * fle;
}

double EstimateFleFromFre(std::size_t fiducialCount, double fre)
{
  return fre / std::sqrt(ExpectedFreSquared(fiducialCount, 1.0));
}

double ExpectedTreSquared(const Points& fiducials, const Eigen::Vector3d& target, double fle)
{
  const size_t n = fiducials.size();
  if (n < 3)
  {
    throw std::invalid_argument("ExpectedTreSquared: fewer than three fiducials (" + std::to_string(n) + ")");
  }
  RequireFinite(fiducials, "ExpectedTreSquared: fiducials");
  if (!target.allFinite() || !std::isfinite(fle))
  {
    throw std::invalid_argument("ExpectedTreSquared: the target or the FLE is NaN or infinite");
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : fiducials)
  {
    centroid += p;
  }
  centroid /= static_cast<double>(n);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : fiducials)
  {
    scatter += (p - centroid) * (p - centroid).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  const Eigen::Vector3d lambda = solver.eigenvalues().cwiseMax(0.0); // sum of squared coordinates along each axis
  const double total = lambda.sum();
  const Eigen::Vector3d r = target - centroid;
  double sum = 0.0;
  for (int k = 0; k < 3; ++k)
  {
    // Squared distance from axis k is the squared norm minus the squared component along it.
    const double fk2 = (total - lambda[k]) / static_cast<double>(n);
    if (!(fk2 > 1e-12 * total / static_cast<double>(n)))
    {
      throw std::invalid_argument("ExpectedTreSquared: the fiducials are collinear");
    }
    const double along = r.dot(solver.eigenvectors().col(k));
    const double dk2 = std::max(0.0, r.squaredNorm() - along * along);
    sum += dk2 / fk2;
  }
  return fle * fle / static_cast<double>(n) * (1.0 + sum / 3.0);
}

std::vector<double> ExpectedTre(const Points& fiducials, const Points& targets, double fle)
{
  std::vector<double> tre;
  tre.reserve(targets.size());
  for (const Eigen::Vector3d& target : targets)
  {
    tre.push_back(std::sqrt(ExpectedTreSquared(fiducials, target, fle)));
  }
  return tre;
}

} // namespace lapnav::registration
