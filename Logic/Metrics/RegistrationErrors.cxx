#include "RegistrationErrors.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace lapnav
{
namespace metrics
{
namespace
{
void RequireFinitePoints(const Points& points, const char* what)
{
  for (std::size_t i = 0; i < points.size(); ++i)
  {
    if (!points[i].allFinite())
    {
      std::ostringstream message;
      message << what << ": point " << i << " has a non-finite coordinate";
      throw std::invalid_argument(message.str());
    }
  }
}

void RequireSameCount(std::size_t a, std::size_t b, const char* what)
{
  if (a != b)
  {
    std::ostringstream message;
    message << what << ": mismatched counts (" << a << " and " << b << ")";
    throw std::invalid_argument(message.str());
  }
}

Eigen::Vector3d Apply(const Eigen::Matrix4d& m, const Eigen::Vector3d& p)
{
  return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>();
}
} // namespace

std::vector<double> PointDistances(const Points& a, const Points& b)
{
  RequireSameCount(a.size(), b.size(), "point distances");
  RequireFinitePoints(a, "point distances");
  RequireFinitePoints(b, "point distances");
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i)
  {
    d[i] = (a[i] - b[i]).norm();
  }
  return d;
}

std::vector<double> TargetRegistrationErrors(const Eigen::Matrix4d& estimated, const Eigen::Matrix4d& truth,
  const Points& targets)
{
  if (!estimated.allFinite() || !truth.allFinite())
  {
    throw std::invalid_argument("target registration error: a transform has a non-finite element");
  }
  RequireFinitePoints(targets, "target registration error");
  std::vector<double> errors(targets.size());
  for (std::size_t i = 0; i < targets.size(); ++i)
  {
    errors[i] = (Apply(estimated, targets[i]) - Apply(truth, targets[i])).norm();
  }
  return errors;
}

double FiducialRegistrationError(const Eigen::Matrix4d& movingToFixed, const Points& moving, const Points& fixed)
{
  RequireSameCount(moving.size(), fixed.size(), "fiducial registration error");
  if (moving.empty())
  {
    throw std::invalid_argument("fiducial registration error: no fiducials");
  }
  RequireFinitePoints(moving, "fiducial registration error");
  RequireFinitePoints(fixed, "fiducial registration error");
  double sum = 0.0;
  for (std::size_t i = 0; i < moving.size(); ++i)
  {
    sum += (Apply(movingToFixed, moving[i]) - fixed[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(moving.size()));
}

double RelativeRmseReduction(double rmseBefore, double rmseAfter)
{
  if (!std::isfinite(rmseBefore) || !std::isfinite(rmseAfter) || rmseAfter < 0.0)
  {
    throw std::invalid_argument("-dRMSE: RMSE values must be finite and non-negative");
  }
  if (!(rmseBefore > 0.0))
  {
    throw std::invalid_argument("-dRMSE: the initial RMSE is 0, the relative reduction is undefined");
  }
  return (rmseBefore - rmseAfter) / rmseBefore;
}

std::vector<double> FiducialStorageErrors(const std::vector<double>& primaryTre, const std::vector<double>& secondaryTre)
{
  RequireSameCount(primaryTre.size(), secondaryTre.size(), "fiducial storage error");
  std::vector<double> increase(primaryTre.size());
  for (std::size_t i = 0; i < primaryTre.size(); ++i)
  {
    if (!std::isfinite(primaryTre[i]) || !std::isfinite(secondaryTre[i]))
    {
      throw std::invalid_argument("fiducial storage error: TRE " + std::to_string(i) + " is not finite");
    }
    increase[i] = secondaryTre[i] - primaryTre[i];
  }
  return increase;
}
} // namespace metrics
} // namespace lapnav
