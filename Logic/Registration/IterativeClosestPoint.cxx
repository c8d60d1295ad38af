#include "IterativeClosestPoint.h"

#include "ClosestPointLocators.h"
#include "HiddenSurfaceRemoval.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace lapnav::registration
{

namespace
{
constexpr double Pi = 3.14159265358979323846;

// Runs body(begin, end) over [0, n) on up to `threads` threads; small inputs
// stay on the calling thread since starting a thread costs tens of microseconds.
template <class Body>
void ParallelFor(size_t n, int threads, Body&& body)
{
  constexpr size_t MinimumPerThread = 4096;
  const size_t useful = std::max<size_t>(1, std::min<size_t>(static_cast<size_t>(std::max(threads, 1)), n / MinimumPerThread));
  if (useful <= 1)
  {
    body(size_t{ 0 }, n);
    return;
  }
  std::vector<std::thread> workers;
  workers.reserve(useful - 1);
  const size_t chunk = (n + useful - 1) / useful;
  for (size_t t = 1; t < useful; ++t)
  {
    const size_t begin = std::min(n, t * chunk);
    const size_t end = std::min(n, begin + chunk);
    workers.emplace_back([&body, begin, end] { body(begin, end); });
  }
  body(size_t{ 0 }, std::min(n, chunk));
  for (std::thread& worker : workers)
  {
    worker.join();
  }
}

// Buffers reused by every iteration, so the loop allocates nothing.
struct Correspondences
{
  Points transformed; ///< moving points under the current transform
  Points target;      ///< their closest fixed points
  Points normal;      ///< fixed normal at the target (point-to-plane)
  std::vector<double> residual;
  std::vector<int> hint; ///< previous closest index: bounds the next search
  std::vector<unsigned char> inlier;
  std::vector<double> scratch;
  size_t inlierCount = 0;
  double rms = 0.0;
};

void SelectInliers(Correspondences& c, const IcpOptions& options)
{
  const size_t n = c.residual.size();
  const double maximum = options.maximumCorrespondenceDistance;
  c.scratch.clear();
  for (size_t i = 0; i < n; ++i)
  {
    if (c.residual[i] <= maximum)
    {
      c.scratch.push_back(c.residual[i]);
    }
  }
  double threshold = maximum;
  if (options.trimmedFraction < 1.0 && !c.scratch.empty())
  {
    const size_t keep = std::max<size_t>(1, static_cast<size_t>(std::ceil(options.trimmedFraction * static_cast<double>(c.scratch.size()))));
    std::nth_element(c.scratch.begin(), c.scratch.begin() + static_cast<long>(keep - 1), c.scratch.end());
    threshold = std::min(threshold, c.scratch[keep - 1]);
  }
  c.inlierCount = 0;
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i)
  {
    c.inlier[i] = c.residual[i] <= threshold ? 1 : 0;
    if (c.inlier[i])
    {
      ++c.inlierCount;
      sum += c.residual[i] * c.residual[i];
    }
  }
  c.rms = c.inlierCount > 0 ? std::sqrt(sum / static_cast<double>(c.inlierCount)) : 0.0;
}

// Arun/Umeyama over the inlier pairs transformed -> target, as an increment.
bool PointToPointStep(const Correspondences& c, bool similarity, Eigen::Matrix4d& step)
{
  Eigen::Vector3d meanMoving = Eigen::Vector3d::Zero();
  Eigen::Vector3d meanFixed = Eigen::Vector3d::Zero();
  const size_t n = c.transformed.size();
  for (size_t i = 0; i < n; ++i)
  {
    if (c.inlier[i])
    {
      meanMoving += c.transformed[i];
      meanFixed += c.target[i];
    }
  }
  const double count = static_cast<double>(c.inlierCount);
  meanMoving /= count;
  meanFixed /= count;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double spread = 0.0;
  for (size_t i = 0; i < n; ++i)
  {
    if (c.inlier[i])
    {
      const Eigen::Vector3d m = c.transformed[i] - meanMoving;
      covariance += (c.target[i] - meanFixed) * m.transpose();
      spread += m.squaredNorm();
    }
  }
  if (!(spread > 0.0))
  {
    return false;
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d s(1.0, 1.0, 1.0);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0)
  {
    s[2] = -1.0;
  }
  const Eigen::Matrix3d rotation = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
  const double scale = similarity ? svd.singularValues().dot(s) / spread : 1.0;
  if (!(scale > 0.0) || !rotation.allFinite())
  {
    return false;
  }
  step = ComposeTransform(rotation, meanFixed - scale * rotation * meanMoving, scale);
  return true;
}

// Solves the first K normal equations, refusing systems whose worst-constrained
// motion (smallest eigenvalue) is negligible against the best one: the pairs
// then do not pin the transform down (e.g. all on one plane).
template <int K>
bool SolveNormalEquations(const Eigen::Matrix<double, 7, 7>& lower, const Eigen::Matrix<double, 7, 1>& atb,
                          Eigen::Matrix<double, 7, 1>& x)
{
  const Eigen::Matrix<double, K, K> system = lower.topLeftCorner<K, K>().template selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, K, K>> eigen(system, Eigen::EigenvaluesOnly);
  const auto values = eigen.eigenvalues();
  if (!(values[0] > 1e-12 * values[K - 1]))
  {
    return false;
  }
  x.head<K>() = -system.ldlt().solve(atb.head<K>());
  return x.allFinite();
}

// Minimises sum (n . (s R p + t - q))^2 linearised at the identity:
// R ~ I + [w]x, s ~ 1 + sigma, about the inliers' centroid for conditioning.
bool PointToPlaneStep(const Correspondences& c, bool similarity, Eigen::Matrix4d& step)
{
  const size_t n = c.transformed.size();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i)
  {
    if (c.inlier[i])
    {
      centre += c.transformed[i];
    }
  }
  centre /= static_cast<double>(c.inlierCount);
  Eigen::Matrix<double, 7, 7> ata = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> atb = Eigen::Matrix<double, 7, 1>::Zero();
  Eigen::Matrix<double, 7, 1> a;
  for (size_t i = 0; i < n; ++i)
  {
    if (!c.inlier[i])
    {
      continue;
    }
    const Eigen::Vector3d p = c.transformed[i] - centre;
    const Eigen::Vector3d& normal = c.normal[i];
    a.head<3>() = p.cross(normal);
    a.segment<3>(3) = normal;
    a[6] = normal.dot(p);
    const double b = normal.dot(c.transformed[i] - c.target[i]);
    ata.selfadjointView<Eigen::Lower>().rankUpdate(a);
    atb += a * b;
  }
  Eigen::Matrix<double, 7, 1> x = Eigen::Matrix<double, 7, 1>::Zero();
  if (!(similarity ? SolveNormalEquations<7>(ata, atb, x) : SolveNormalEquations<6>(ata, atb, x)))
  {
    return false;
  }
  const Eigen::Vector3d w = x.head<3>();
  const double angle = w.norm();
  // The exact rotation of the linearised angle keeps the transform orthonormal.
  const Eigen::Matrix3d rotation =
    angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  const double scale = similarity ? 1.0 + x[6] : 1.0;
  if (!(scale > 0.0))
  {
    return false;
  }
  const Eigen::Vector3d t = x.segment<3>(3);
  step = ComposeTransform(rotation, centre + t - scale * rotation * centre, scale);
  return true;
}

double RotationAngleDegrees(const Eigen::Matrix3d& rotationTimesScale)
{
  const Eigen::Matrix3d r = rotationTimesScale / std::cbrt(rotationTimesScale.determinant());
  const double cosine = std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(cosine) * 180.0 / Pi;
}

// Besl and McKay's accelerated ICP (section IV.C): when the last steps of the
// registration state vector point the same way, extrapolate along them with a
// line or parabola fitted to the registration MSE. The state is the rotation
// quaternion and the position of the moving centroid over the points' RMS
// radius, so that rotation and translation are commensurate.
using StateVector = Eigen::Matrix<double, 7, 1>;

struct Accelerator
{
  Eigen::Vector3d origin = Eigen::Vector3d::Zero(); ///< moving centroid, moving coordinates
  double length = 1.0;                              ///< RMS radius of the moving points, mm
  StateVector states[3];
  double mse[3] = { 0, 0, 0 };
  int count = 0;
  double previousAngle = 180.0;
  bool pending = false; ///< the current transform is an unverified extrapolation
  Eigen::Matrix4d fallback = Eigen::Matrix4d::Identity();
  double fallbackMse = 0.0;

  StateVector State(const Eigen::Matrix4d& transform) const
  {
    Eigen::Quaterniond q(Eigen::Matrix3d(transform.topLeftCorner<3, 3>()));
    if (q.w() < 0.0)
    {
      q.coeffs() *= -1.0;
    }
    StateVector state;
    state << q.w(), q.x(), q.y(), q.z(), TransformPoint(transform, this->origin) / this->length;
    return state;
  }

  Eigen::Matrix4d Transform(const StateVector& state) const
  {
    const Eigen::Quaterniond q = Eigen::Quaterniond(state[0], state[1], state[2], state[3]).normalized();
    const Eigen::Matrix3d r = q.toRotationMatrix();
    return ComposeTransform(r, state.tail<3>() * this->length - r * this->origin);
  }

  /// Records the state after a plain step; returns an extrapolated transform, or nothing.
  std::optional<Eigen::Matrix4d> Record(const Eigen::Matrix4d& transform, double registrationMse)
  {
    this->states[0] = this->states[1];
    this->states[1] = this->states[2];
    this->states[2] = this->State(transform);
    this->mse[0] = this->mse[1];
    this->mse[1] = this->mse[2];
    this->mse[2] = registrationMse;
    this->count = std::min(this->count + 1, 3);
    if (this->count < 3)
    {
      return std::nullopt;
    }
    const StateVector newer = this->states[2] - this->states[1];
    const StateVector older = this->states[1] - this->states[0];
    const double a = newer.norm();
    const double b = older.norm();
    if (!(a > 0.0) || !(b > 0.0))
    {
      return std::nullopt;
    }
    const double angle = std::acos(std::clamp(newer.dot(older) / (a * b), -1.0, 1.0)) * 180.0 / Pi;
    const bool aligned = angle < 10.0 && this->previousAngle < 10.0;
    this->previousAngle = angle;
    if (!aligned)
    {
      return std::nullopt;
    }
    // MSE against arc length v along the path: v = 0 now, -a and -(a + b) before.
    const double v[3] = { -(a + b), -a, 0.0 };
    const double d[3] = { this->mse[0], this->mse[1], this->mse[2] };
    const double meanV = (v[0] + v[1] + v[2]) / 3.0;
    const double meanD = (d[0] + d[1] + d[2]) / 3.0;
    double sxx = 0.0, sxy = 0.0;
    for (int k = 0; k < 3; ++k)
    {
      sxx += (v[k] - meanV) * (v[k] - meanV);
      sxy += (v[k] - meanV) * (d[k] - meanD);
    }
    const double slope = sxy / sxx;
    const double v1 = slope < 0.0 ? -(meanD - slope * meanV) / slope : -1.0; // where the line reaches zero
    // Parabola through the three points (divided differences): its minimum.
    const double f01 = (d[1] - d[0]) / (v[1] - v[0]);
    const double f12 = (d[2] - d[1]) / (v[2] - v[1]);
    const double curvature = (f12 - f01) / (v[2] - v[0]);
    const double linear = f12 - curvature * (v[1] + v[2]);
    const double v2 = curvature > 0.0 ? -linear / (2.0 * curvature) : -1.0;
    const double vmax = 25.0 * a;
    double step = 0.0;
    if ((0.0 < v2 && v2 < v1 && v1 < vmax) || (0.0 < v2 && v2 < vmax && vmax < v1))
    {
      step = v2;
    }
    else if ((0.0 < v1 && v1 < v2 && v2 < vmax) || (0.0 < v1 && v1 < vmax && vmax < v2) || (v2 <= 0.0 && 0.0 < v1 && v1 < vmax))
    {
      step = v1;
    }
    else if (v1 > vmax && v2 > vmax)
    {
      step = vmax;
    }
    if (!(step > 0.0))
    {
      return std::nullopt;
    }
    this->count = 0; // the path restarts after a jump
    this->previousAngle = 180.0;
    return this->Transform(this->states[2] + (step / a) * newer);
  }
};

// Mean squared distance of the inlier pairs after `step`: the registration MSE
// that Besl and McKay extrapolate.
double RegistrationMse(const Correspondences& c, const Eigen::Matrix4d& step)
{
  double sum = 0.0;
  for (size_t i = 0; i < c.transformed.size(); ++i)
  {
    if (c.inlier[i])
    {
      sum += (c.target[i] - TransformPoint(step, c.transformed[i])).squaredNorm();
    }
  }
  return sum / static_cast<double>(c.inlierCount);
}

void ValidateOptions(const IcpOptions& options)
{
  if (options.maximumIterations < 0)
  {
    throw std::invalid_argument("ICP: option maximumIterations must be >= 0");
  }
  if (!(options.trimmedFraction > 0.0 && options.trimmedFraction <= 1.0))
  {
    throw std::invalid_argument("ICP: option trimmedFraction must be in (0, 1]");
  }
  if (!(options.maximumCorrespondenceDistance > 0.0))
  {
    throw std::invalid_argument("ICP: option maximumCorrespondenceDistance must be > 0");
  }
  if (!(options.relativeRmsTolerance >= 0.0) || !(options.rotationTolerance >= 0.0) ||
      !(options.translationTolerance >= 0.0))
  {
    throw std::invalid_argument("ICP: option tolerances must be >= 0");
  }
  if (options.visibleFrom && !options.visibleFrom->allFinite())
  {
    throw std::invalid_argument("ICP: option visibleFrom is NaN or infinite");
  }
  if (options.threads < 1)
  {
    throw std::invalid_argument("ICP: option threads must be >= 1");
  }
  RequireSimilarityTransform(options.initialTransform, "ICP: option initialTransform");
  if (!options.similarity &&
      std::abs(options.initialTransform.topLeftCorner<3, 3>().determinant() - 1.0) > 1e-6)
  {
    throw std::invalid_argument("ICP: option initialTransform scales, but similarity is off");
  }
}
} // namespace

std::string ToString(IcpStopReason reason)
{
  switch (reason)
  {
    case IcpStopReason::ConvergedRms: return "converged (RMS)";
    case IcpStopReason::ConvergedTransform: return "converged (transform)";
    case IcpStopReason::MaximumIterations: return "maximum iterations";
    case IcpStopReason::TooFewInliers: return "too few inliers";
    case IcpStopReason::Degenerate: return "degenerate";
  }
  return "unknown";
}

std::string ToString(IcpMethod method)
{
  switch (method)
  {
    case IcpMethod::PointToPoint: return "point-to-point";
    case IcpMethod::PointToPlane: return "point-to-plane";
    case IcpMethod::PointToSurface: return "point-to-surface";
  }
  return "unknown";
}

IcpResult RegisterIcp(const Points& moving, const Surface& fixedInput, const IcpOptions& options)
{
  ValidateOptions(options);
  const IcpMethod method = options.method;
  const size_t minimumPairs = method == IcpMethod::PointToPlane ? (options.similarity ? 7 : 6) : 3;
  if (moving.empty())
  {
    throw std::invalid_argument("ICP: the moving point set is empty");
  }
  if (fixedInput.points.empty())
  {
    throw std::invalid_argument("ICP: the fixed point set is empty");
  }
  if (moving.size() < minimumPairs)
  {
    throw std::invalid_argument("ICP: " + ToString(method) + " needs at least " + std::to_string(minimumPairs) +
                                " moving points, got " + std::to_string(moving.size()));
  }
  RequireFinite(moving, "ICP: moving");
  RequireFinite(fixedInput.points, "ICP: fixed");
  if (!fixedInput.normals.empty())
  {
    if (fixedInput.normals.size() != fixedInput.points.size())
    {
      throw std::invalid_argument("ICP: " + std::to_string(fixedInput.normals.size()) + " fixed normals for " +
                                  std::to_string(fixedInput.points.size()) + " fixed points");
    }
    RequireFinite(fixedInput.normals, "ICP: fixed normals");
  }
  if (method == IcpMethod::PointToSurface && fixedInput.triangles.empty())
  {
    throw std::invalid_argument("ICP: point-to-surface needs a fixed mesh, but it has no triangles");
  }

  // Normals come from the whole mesh, before culling, so faces at the edge of the visible part keep true normals.
  Surface prepared;
  const Surface* fixed = &fixedInput;
  if (method == IcpMethod::PointToPlane && fixedInput.normals.empty())
  {
    prepared = fixedInput;
    prepared.normals = fixedInput.triangles.empty() ? EstimateNormals(fixedInput.points)
                                                    : ComputeVertexNormals(fixedInput.points, fixedInput.triangles);
    fixed = &prepared;
  }
  if (options.visibleFrom)
  {
    if (fixed->triangles.empty() && fixed->normals.empty())
    {
      throw std::invalid_argument("ICP: hidden-surface removal needs fixed normals or triangles");
    }
    VisibilityOptions visibility;
    visibility.rayCasting = options.visibilityRayCasting;
    Surface visible = VisiblePart(*fixed, *options.visibleFrom, visibility);
    if (visible.points.empty())
    {
      throw std::invalid_argument("ICP: no part of the fixed surface faces the visibleFrom position");
    }
    prepared = std::move(visible);
    fixed = &prepared;
  }
  if (method == IcpMethod::PointToSurface && fixed->triangles.empty())
  {
    throw std::invalid_argument("ICP: point-to-surface needs a fixed mesh, but it has no triangles");
  }

  std::unique_ptr<PointLocator> pointLocator;
  std::unique_ptr<TriangleLocator> triangleLocator;
  if (method == IcpMethod::PointToSurface)
  {
    triangleLocator = std::make_unique<TriangleLocator>(fixed->points, fixed->triangles);
  }
  else
  {
    pointLocator = std::make_unique<PointLocator>(fixed->points);
  }

  const size_t n = moving.size();
  Correspondences c;
  c.transformed.resize(n);
  c.target.resize(n);
  c.normal.resize(method == IcpMethod::PointToPlane ? n : 0);
  c.residual.resize(n);
  c.hint.assign(n, -1);
  c.inlier.assign(n, 0);
  c.scratch.reserve(n);

  auto correspond = [&](const Eigen::Matrix4d& transform) {
    const Eigen::Matrix3d a = transform.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = transform.topRightCorner<3, 1>();
    ParallelFor(n, options.threads, [&](size_t begin, size_t end) {
      for (size_t i = begin; i < end; ++i)
      {
        const Eigen::Vector3d y = a * moving[i] + t;
        c.transformed[i] = y;
        const ClosestPoint closest =
          triangleLocator ? triangleLocator->Closest(y, c.hint[i]) : pointLocator->Nearest(y, c.hint[i]);
        c.hint[i] = closest.index;
        c.target[i] = closest.point;
        if (method == IcpMethod::PointToPlane)
        {
          c.normal[i] = fixed->normals[closest.index];
          c.residual[i] = std::abs(c.normal[i].dot(y - closest.point));
        }
        else
        {
          c.residual[i] = std::sqrt(closest.squaredDistance);
        }
      }
    });
    SelectInliers(c, options);
  };

  // Extrapolation applies to the Arun/Umeyama update of a rigid transform; the
  // point-to-plane step is already second order.
  const bool accelerate = options.accelerate && !options.similarity && method != IcpMethod::PointToPlane;
  Accelerator accelerator;
  if (accelerate)
  {
    for (const Eigen::Vector3d& p : moving)
    {
      accelerator.origin += p;
    }
    accelerator.origin /= static_cast<double>(n);
    double spread = 0.0;
    for (const Eigen::Vector3d& p : moving)
    {
      spread += (p - accelerator.origin).squaredNorm();
    }
    accelerator.length = std::max(std::sqrt(spread / static_cast<double>(n)), 1e-9);
  }

  IcpResult result;
  Eigen::Matrix4d transform = options.initialTransform;
  bool stopped = false;
  bool current = false; // whether c holds the correspondences of `transform`
  double previousRms = 0.0;
  double olderRms = 0.0;
  Eigen::Matrix4d previousTransform = transform;
  std::ostringstream message;
  for (int iteration = 0; iteration < options.maximumIterations && !stopped; ++iteration)
  {
    correspond(transform);
    current = true;
    if (accelerator.pending)
    {
      // An extrapolation must do at least as well as the plain step it started from.
      accelerator.pending = false;
      if (c.inlierCount < minimumPairs || c.rms * c.rms > accelerator.fallbackMse)
      {
        transform = accelerator.fallback;
        correspond(transform);
      }
    }
    if (c.inlierCount < minimumPairs)
    {
      result.stopReason = IcpStopReason::TooFewInliers;
      message << "stopped after " << result.iterations << " iterations: " << c.inlierCount << " inlier pairs, "
              << ToString(method) << " needs " << minimumPairs
              << " (check the initial transform and maximumCorrespondenceDistance)";
      stopped = true;
      break;
    }
    if (iteration > 0 && std::abs(previousRms - c.rms) <= options.relativeRmsTolerance * previousRms)
    {
      result.stopReason = IcpStopReason::ConvergedRms;
      message << "converged after " << result.iterations << " iterations: RMS changed by less than "
              << options.relativeRmsTolerance << " (relative)";
      stopped = true;
      break;
    }
    // Near the optimum a few points can flip between two closest fixed points
    // for ever: the RMS then repeats with period two while each step stays
    // finite. Keep the better of the two poses and stop.
    if (iteration > 1 && std::abs(olderRms - c.rms) <= options.relativeRmsTolerance * olderRms)
    {
      if (previousRms < c.rms)
      {
        transform = previousTransform;
        current = false;
      }
      result.stopReason = IcpStopReason::ConvergedRms;
      message << "converged after " << result.iterations
              << " iterations: the correspondences alternate between two sets, RMS repeats to "
              << options.relativeRmsTolerance << " (relative)";
      stopped = true;
      break;
    }
    olderRms = previousRms;
    previousRms = c.rms;
    previousTransform = transform;
    Eigen::Matrix4d step;
    const bool solved = method == IcpMethod::PointToPlane ? PointToPlaneStep(c, options.similarity, step)
                                                          : PointToPointStep(c, options.similarity, step);
    if (!solved)
    {
      result.stopReason = IcpStopReason::Degenerate;
      message << "stopped after " << result.iterations
              << " iterations: the inlier pairs do not determine a transform (degenerate geometry)";
      stopped = true;
      break;
    }
    transform = step * transform;
    current = false;
    ++result.iterations;
    if (options.iterationCallback)
    {
      options.iterationCallback(result.iterations, c.rms);
    }
    if (accelerate)
    {
      const double registrationMse = RegistrationMse(c, step);
      if (const std::optional<Eigen::Matrix4d> jump = accelerator.Record(transform, registrationMse))
      {
        accelerator.pending = true;
        accelerator.fallback = transform;
        accelerator.fallbackMse = registrationMse;
        transform = *jump;
      }
    }
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& y : c.transformed)
    {
      centroid += y;
    }
    centroid /= static_cast<double>(n);
    const double moved = (TransformPoint(step, centroid) - centroid).norm();
    const double rotated = RotationAngleDegrees(step.topLeftCorner<3, 3>());
    if (rotated < options.rotationTolerance && moved < options.translationTolerance)
    {
      if (accelerator.pending)
      {
        accelerator.pending = false;
        transform = accelerator.fallback;
      }
      result.stopReason = IcpStopReason::ConvergedTransform;
      message << "converged after " << result.iterations << " iterations: last step " << rotated << " deg, " << moved
              << " mm";
      stopped = true;
    }
  }
  if (!stopped)
  {
    result.stopReason = IcpStopReason::MaximumIterations;
    message << "reached the maximum of " << options.maximumIterations << " iterations without converging";
  }
  if (!current)
  {
    correspond(transform);
  }
  result.transform = transform;
  result.scale = std::cbrt(transform.topLeftCorner<3, 3>().determinant());
  result.rms = c.rms;
  result.inlierFraction = static_cast<double>(c.inlierCount) / static_cast<double>(n);
  result.residuals = std::move(c.residual);
  result.inliers = std::move(c.inlier);
  result.message = message.str();
  return result;
}

} // namespace lapnav::registration
