#include "FreeFormDeformation.h"

#include "ClosestPointLocators.h"

#include <Eigen/LU>
#include <Eigen/SparseCore>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace lapnav::deformable
{
namespace
{
constexpr int Order = 3;
// A grid this large would need gigabytes; the registration limit is lower
// still because its normal equations hold 7^D entries per control point.
constexpr double MaximumGridControlPoints = 1e7;
constexpr double MaximumRegistrationControlPoints = 1e5;

template <int D>
constexpr int SupportSize()
{
  return D == 2 ? 16 : 64;
}

void CubicWeights(double t, double w[4])
{
  const double t2 = t * t;
  const double t3 = t2 * t;
  const double u = 1.0 - t;
  w[0] = u * u * u / 6.0;
  w[1] = (4.0 - 6.0 * t2 + 3.0 * t3) / 6.0;
  w[2] = (1.0 + 3.0 * t + 3.0 * t2 - 3.0 * t3) / 6.0;
  w[3] = t3 / 6.0;
}

void CubicWeightDerivatives(double t, double dw[4])
{
  const double u = 1.0 - t;
  dw[0] = -0.5 * u * u;
  dw[1] = -2.0 * t + 1.5 * t * t;
  dw[2] = 0.5 + t - 1.5 * t * t;
  dw[3] = 0.5 * t * t;
}

// The cubic B-spline kernel (centred, support (-2, 2)) and its derivatives.
double Kernel(double x, int derivative)
{
  const double a = std::fabs(x);
  const double s = x < 0 ? -1.0 : 1.0;
  if (a >= 2.0)
  {
    return 0.0;
  }
  if (a < 1.0)
  {
    switch (derivative)
    {
      case 0:
        return (4.0 - 6.0 * a * a + 3.0 * a * a * a) / 6.0;
      case 1:
        return s * (-2.0 * a + 1.5 * a * a);
      default:
        return -2.0 + 3.0 * a;
    }
  }
  const double b = 2.0 - a;
  switch (derivative)
  {
    case 0:
      return b * b * b / 6.0;
    case 1:
      return -s * 0.5 * b * b;
    default:
      return b;
  }
}

bool AlmostEqualUlps(double a, double b, int ulps)
{
  double lo = b;
  double hi = b;
  for (int i = 0; i < ulps; ++i)
  {
    lo = std::nextafter(lo, -std::numeric_limits<double>::infinity());
    hi = std::nextafter(hi, std::numeric_limits<double>::infinity());
  }
  return a >= lo && a <= hi;
}

double StepDownUlps(double v, int ulps)
{
  for (int i = 0; i < ulps; ++i)
  {
    v = std::nextafter(v, -std::numeric_limits<double>::infinity());
  }
  return v;
}

// The 4 supporting control points and their weights on each axis, following
// ITK 5.2's BSplineTransform::InsideValidRegion and
// BSplineInterpolationWeightFunction (start = floor(c + 1/2 - 3/2)).
template <int D>
bool SupportWeights(const BSplineGrid<D>& grid, const Eigen::Matrix<double, D, 1>& point, int start[D],
  double w[D][4], double dw[D][4])
{
  Eigen::Matrix<double, D, 1> index = grid.ContinuousIndex(point);
  for (int a = 0; a < D; ++a)
  {
    double c = index[a];
    if (!std::isfinite(c))
    {
      return false;
    }
    const double minLimit = 0.5 * (Order - 1);
    const double maxLimit = grid.size[a] - 0.5 * (Order - 1) - 1.0;
    if (AlmostEqualUlps(c, maxLimit, 4))
    {
      c = StepDownUlps(maxLimit, 6);
    }
    else if (c >= maxLimit || c < minLimit)
    {
      return false;
    }
    start[a] = static_cast<int>(std::floor(c + 0.5 - Order / 2.0));
    start[a] = std::max(0, std::min(start[a], grid.size[a] - (Order + 1)));
    const double t = c - start[a] - 1.0;
    CubicWeights(t, w[a]);
    if (dw)
    {
      CubicWeightDerivatives(t, dw[a]);
    }
  }
  return true;
}

// Linear control point indices and weights of the 4^D supporting nodes.
template <int D>
bool SupportRow(const BSplineGrid<D>& grid, const Eigen::Matrix<double, D, 1>& point, int* indices, double* weights)
{
  int start[D];
  double w[D][4];
  if (!SupportWeights<D>(grid, point, start, w, nullptr))
  {
    return false;
  }
  int n = 0;
  if constexpr (D == 3)
  {
    for (int k = 0; k < 4; ++k)
    {
      for (int j = 0; j < 4; ++j)
      {
        for (int i = 0; i < 4; ++i)
        {
          indices[n] = (start[0] + i) + grid.size[0] * ((start[1] + j) + grid.size[1] * (start[2] + k));
          weights[n] = w[0][i] * w[1][j] * w[2][k];
          ++n;
        }
      }
    }
  }
  else
  {
    for (int j = 0; j < 4; ++j)
    {
      for (int i = 0; i < 4; ++i)
      {
        indices[n] = (start[0] + i) + grid.size[0] * (start[1] + j);
        weights[n] = w[0][i] * w[1][j];
        ++n;
      }
    }
  }
  return true;
}

template <int D>
Eigen::Vector3d To3(const Eigen::Matrix<double, D, 1>& p)
{
  if constexpr (D == 3)
  {
    return p;
  }
  else
  {
    return Eigen::Vector3d(p[0], p[1], 0.0);
  }
}

template <int D>
void RequirePoints(const PointsT<D>& points, const std::string& what)
{
  if (points.empty())
  {
    throw std::invalid_argument("FFD: the " + what + " point set is empty");
  }
  for (size_t i = 0; i < points.size(); ++i)
  {
    if (!points[i].allFinite())
    {
      throw std::invalid_argument(
        "FFD: the " + what + " point set has a NaN or infinite coordinate (point " + std::to_string(i) + ")");
    }
  }
}

template <int D>
void BoundingBox(const PointsT<D>& points, Eigen::Matrix<double, D, 1>& low, Eigen::Matrix<double, D, 1>& high)
{
  low = points.front();
  high = points.front();
  for (const auto& p : points)
  {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
}

// 1-D Gram matrices of the kernel's derivatives over the support region
// [1, n - 2] of an axis in index units: G(p)_ij = integral B^(p)(t - i) B^(p)(t - j) dt.
// Each piece is a polynomial of degree <= 6, so 4-point Gauss-Legendre is exact.
Eigen::MatrixXd Gram1D(int n, int derivative)
{
  static const double nodes[4] = { -0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526 };
  static const double gaussWeights[4] = { 0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
    0.3478548451374538 };
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(n, n);
  for (int m = 1; m < n - 2; ++m)
  {
    for (int q = 0; q < 4; ++q)
    {
      const double t = m + 0.5 + 0.5 * nodes[q];
      const double gw = 0.5 * gaussWeights[q];
      for (int i = std::max(0, m - 2); i <= std::min(n - 1, m + 3); ++i)
      {
        const double bi = Kernel(t - i, derivative);
        if (bi == 0.0)
        {
          continue;
        }
        for (int j = std::max(0, m - 2); j <= std::min(n - 1, m + 3); ++j)
        {
          g(i, j) += gw * bi * Kernel(t - j, derivative);
        }
      }
    }
  }
  return g;
}

// The thin-plate bending energy of one displacement component, summed over
// second derivatives of integral (d2u/dx_a dx_b)^2 dV, is c^T B c with B a
// sum of Kronecker products of the 1-D Gram matrices (the tensor-product
// basis factorises every integral), so B c is applied axis by axis without
// ever forming B's 7^D-wide rows.
template <int D>
struct BendingOperator
{
  using Dense = Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::RowMajor>;
  std::array<int, D> size{};
  std::array<long long, D> stride{};
  long long count = 0;
  // g[a][p]: derivative order p along axis a, physical units (d/dx = d/dt / s, dx = s dt).
  Eigen::MatrixXd g[D][3];
  std::vector<std::pair<std::array<int, 3>, double>> terms;

  // order 2: the thin-plate bending energy; order 1: the membrane energy
  // integral sum_a (du/dx_a)^2 dV (first derivatives).
  explicit BendingOperator(const BSplineGrid<D>& grid, int order = 2)
  {
    count = 1;
    for (int a = 0; a < D; ++a)
    {
      size[static_cast<size_t>(a)] = grid.size[static_cast<size_t>(a)];
      stride[static_cast<size_t>(a)] = count;
      count *= grid.size[static_cast<size_t>(a)];
      const double s = grid.spacing[a];
      for (int p = 0; p < 3; ++p)
      {
        g[a][p] = Gram1D(grid.size[static_cast<size_t>(a)], p) * std::pow(s, 1.0 - 2.0 * p);
      }
    }
    if (order == 1)
    {
      if constexpr (D == 3)
      {
        terms = { { { 1, 0, 0 }, 1.0 }, { { 0, 1, 0 }, 1.0 }, { { 0, 0, 1 }, 1.0 } };
      }
      else
      {
        terms = { { { 1, 0, 0 }, 1.0 }, { { 0, 1, 0 }, 1.0 } };
      }
    }
    else if constexpr (D == 3)
    {
      terms = { { { 2, 0, 0 }, 1.0 }, { { 0, 2, 0 }, 1.0 }, { { 0, 0, 2 }, 1.0 }, { { 1, 1, 0 }, 2.0 },
        { { 1, 0, 1 }, 2.0 }, { { 0, 1, 1 }, 2.0 } };
    }
    else
    {
      terms = { { { 2, 0, 0 }, 1.0 }, { { 0, 2, 0 }, 1.0 }, { { 1, 1, 0 }, 2.0 } };
    }
  }

  // out = (G along `axis`) in, for every line of the grid along that axis.
  void ApplyAxis(const Dense& in, int axis, const Eigen::MatrixXd& gram, Dense& out) const
  {
    const long long st = stride[static_cast<size_t>(axis)];
    const int n = size[static_cast<size_t>(axis)];
    const long long outer = count / (st * n);
    out.resize(in.rows(), D);
    for (long long high = 0; high < outer; ++high)
    {
      for (int i = 0; i < n; ++i)
      {
        const int lo = std::max(0, i - 3);
        const int hi = std::min(n - 1, i + 3);
        const long long lineStart = st * n * high;
        for (long long low = 0; low < st; ++low)
        {
          const long long p = low + st * i + lineStart;
          Eigen::Matrix<double, 1, D> sum = Eigen::Matrix<double, 1, D>::Zero();
          for (int i2 = lo; i2 <= hi; ++i2)
          {
            sum += gram(i, i2) * in.row(low + st * i2 + lineStart);
          }
          out.row(p) = sum;
        }
      }
    }
  }

  Dense Apply(const Dense& c) const
  {
    Dense result = Dense::Zero(c.rows(), D);
    Dense a(c.rows(), D);
    Dense b(c.rows(), D);
    for (const auto& term : terms)
    {
      ApplyAxis(c, 0, g[0][term.first[0]], a);
      ApplyAxis(a, 1, g[1][term.first[1]], b);
      if constexpr (D == 3)
      {
        ApplyAxis(b, 2, g[2][term.first[2]], a);
        result += term.second * a;
      }
      else
      {
        result += term.second * b;
      }
    }
    return result;
  }

  Eigen::VectorXd Diagonal() const
  {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(count);
    for (long long p = 0; p < count; ++p)
    {
      for (const auto& term : terms)
      {
        double v = term.second;
        for (int a = 0; a < D; ++a)
        {
          const int i = static_cast<int>((p / stride[static_cast<size_t>(a)]) % size[static_cast<size_t>(a)]);
          v *= g[a][term.first[a]](i, i);
        }
        d[p] += v;
      }
    }
    return d;
  }
};

// The moving points' B-spline weights: W (n x m, 4^D non-zeros a row) as
// flat arrays, applied as W c and W^T y without a sparse matrix.
template <int D>
struct WeightRows
{
  using Dense = Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::RowMajor>;
  static constexpr int Support = SupportSize<D>();
  int n = 0;
  long long m = 0;
  std::vector<int> index;
  std::vector<double> weight;

  Dense Forward(const Dense& c) const
  {
    Dense y(n, D);
    for (int i = 0; i < n; ++i)
    {
      Eigen::Matrix<double, 1, D> sum = Eigen::Matrix<double, 1, D>::Zero();
      const size_t base = static_cast<size_t>(i) * Support;
      for (int s = 0; s < Support; ++s)
      {
        sum += weight[base + s] * c.row(index[base + s]);
      }
      y.row(i) = sum;
    }
    return y;
  }

  Dense Adjoint(const Dense& y) const
  {
    Dense c = Dense::Zero(m, D);
    for (int i = 0; i < n; ++i)
    {
      const size_t base = static_cast<size_t>(i) * Support;
      const Eigen::Matrix<double, 1, D> yi = y.row(i);
      for (int s = 0; s < Support; ++s)
      {
        c.row(index[base + s]) += weight[base + s] * yi;
      }
    }
    return c;
  }

  // diag(W^T diag(q) W).
  Eigen::VectorXd Diagonal(const Eigen::VectorXd& q) const
  {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(m);
    for (int i = 0; i < n; ++i)
    {
      const size_t base = static_cast<size_t>(i) * Support;
      for (int s = 0; s < Support; ++s)
      {
        d[index[base + s]] += q[i] * weight[base + s] * weight[base + s];
      }
    }
    return d;
  }
};

struct Timer
{
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  double Seconds() const
  {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
};

// Jacobi-preconditioned conjugate gradients (Hestenes and Stiefel 1952) on
// the D right-hand sides at once, warm-started from x. A direct factorisation
// of these 7^D-stencil normal equations fills in badly (seconds for a 19^3
// grid); CG from the previous iterate needs only a few products, because
// consecutive Gauss-Newton systems differ little.
template <typename Dense, typename Operator>
int ConjugateGradient(const Operator& h, const Eigen::VectorXd& diagonal, const Dense& b, Dense& x, double tolerance,
  int maximum)
{
  constexpr int Columns = Dense::ColsAtCompileTime;
  const Eigen::VectorXd inverseDiagonal = diagonal.cwiseMax(std::numeric_limits<double>::min()).cwiseInverse();
  Dense r = b - h(x);
  Dense z = inverseDiagonal.asDiagonal() * r;
  Dense p = z;
  Eigen::Matrix<double, 1, Columns> rz = r.cwiseProduct(z).colwise().sum();
  const Eigen::Matrix<double, 1, Columns> limit =
    (tolerance * b.colwise().norm()).cwiseMax(std::numeric_limits<double>::min());
  int iteration = 0;
  for (; iteration < maximum; ++iteration)
  {
    if ((r.colwise().norm().array() <= limit.array()).all())
    {
      break;
    }
    const Dense hp = h(p);
    const Eigen::Matrix<double, 1, Columns> php = p.cwiseProduct(hp).colwise().sum();
    for (int a = 0; a < Columns; ++a)
    {
      const double alpha = php[a] > 0 ? rz[a] / php[a] : 0.0;
      x.col(a) += alpha * p.col(a);
      r.col(a) -= alpha * hp.col(a);
    }
    z = inverseDiagonal.asDiagonal() * r;
    const Eigen::Matrix<double, 1, Columns> rzNext = r.cwiseProduct(z).colwise().sum();
    for (int a = 0; a < Columns; ++a)
    {
      const double beta = rz[a] > 0 ? rzNext[a] / rz[a] : 0.0;
      p.col(a) = z.col(a) + beta * p.col(a);
    }
    rz = rzNext;
  }
  return iteration;
}

std::string Number(double v)
{
  std::ostringstream s;
  s << v;
  return s.str();
}

// Closest points in the fixed set (3-D locator; 2-D points lie in z = 0).
template <int D>
struct Matcher
{
  registration::Points fixed3;
  std::unique_ptr<registration::PointLocator> fixedLocator;
  std::vector<int> hints;

  explicit Matcher(const PointsT<D>& fixed)
  {
    fixed3.reserve(fixed.size());
    for (const auto& p : fixed)
    {
      fixed3.push_back(To3<D>(p));
    }
    fixedLocator = std::make_unique<registration::PointLocator>(fixed3);
  }
};

template <int D>
double ClosestPointRmseT(const PointsT<D>& from, const PointsT<D>& to)
{
  RequirePoints<D>(from, "first");
  RequirePoints<D>(to, "second");
  Matcher<D> matcher(to);
  double sum = 0.0;
  int hint = -1;
  for (const auto& p : from)
  {
    registration::ClosestPoint c = matcher.fixedLocator->Nearest(To3<D>(p), hint);
    hint = c.index;
    sum += c.squaredDistance;
  }
  return std::sqrt(sum / static_cast<double>(from.size()));
}


template <int D>
GridOptions CoarserGrid(const GridOptions& grid, int halvings)
{
  GridOptions coarse = grid;
  const double factor = std::pow(2.0, halvings);
  if (grid.controlPoints)
  {
    coarse.controlPoints = std::max(Order + 1, static_cast<int>(std::ceil((*grid.controlPoints - Order) / factor)) + Order);
  }
  else if (grid.spacing)
  {
    coarse.spacing = *grid.spacing * factor;
  }
  else
  {
    coarse.gridFraction = std::max(1.0, grid.gridFraction / factor);
  }
  return coarse;
}

void CheckOptions(const FfdOptions& options)
{
  if (!(options.bendingWeight >= 0.0) || !std::isfinite(options.bendingWeight))
  {
    throw std::invalid_argument("FFD: option bendingWeight must be a finite number >= 0, got " +
      Number(options.bendingWeight));
  }
  if (options.maximumIterations < 0)
  {
    throw std::invalid_argument("FFD: option maximumIterations must be >= 0, got " +
      std::to_string(options.maximumIterations));
  }
  if (!(options.relativeCostTolerance >= 0.0))
  {
    throw std::invalid_argument("FFD: option relativeCostTolerance must be >= 0, got " +
      Number(options.relativeCostTolerance));
  }
  if (options.levels < 1 || options.levels > 6)
  {
    throw std::invalid_argument("FFD: option levels must be in 1..6, got " + std::to_string(options.levels));
  }
  if (!(options.damping >= 0.0) || !std::isfinite(options.damping))
  {
    throw std::invalid_argument("FFD: option damping must be a finite number >= 0, got " + Number(options.damping));
  }
  if (!(options.membraneWeight >= 0.0) || !std::isfinite(options.membraneWeight))
  {
    throw std::invalid_argument("FFD: option membraneWeight must be a finite number >= 0, got " +
      Number(options.membraneWeight));
  }
  if (options.displacementWeight &&
    (!(*options.displacementWeight >= 0.0) || !std::isfinite(*options.displacementWeight)))
  {
    throw std::invalid_argument("FFD: option displacementWeight must be a finite number >= 0, got " +
      Number(*options.displacementWeight));
  }
  if (options.jacobianFloor && (!std::isfinite(*options.jacobianFloor) || *options.jacobianFloor >= 1.0))
  {
    throw std::invalid_argument("FFD: option jacobianFloor must be a finite number below 1, got " +
      Number(*options.jacobianFloor));
  }
  if (options.jacobianSamples < 2 || options.jacobianSamples > 1000)
  {
    throw std::invalid_argument("FFD: option jacobianSamples must be in 2..1000, got " +
      std::to_string(options.jacobianSamples));
  }
}

double DisplacementWeight(const FfdOptions& options)
{
  if (options.displacementWeight)
  {
    return *options.displacementWeight;
  }
  return options.correspondence == Correspondence::FixedToMoving ? 0.1 : 0.01;
}

template <int D>
FfdResultT<D> RegisterFfdT(const PointsT<D>& moving, const PointsT<D>& fixed, const FfdOptions& options)
{
  using Vector = Eigen::Matrix<double, D, 1>;
  using Dense = Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::RowMajor>;
  Timer timer;
  RequirePoints<D>(moving, "moving");
  RequirePoints<D>(fixed, "fixed");
  CheckOptions(options);
  auto report = [&](double fraction, const std::string& stage) {
    if (options.progress && !options.progress(fraction, stage))
    {
      throw std::runtime_error("FFD: cancelled");
    }
  };

  const int n = static_cast<int>(moving.size());
  const int nf = static_cast<int>(fixed.size());
  const bool useMovingToFixed = options.correspondence != Correspondence::FixedToMoving;
  const bool useFixedToMoving = options.correspondence != Correspondence::MovingToFixed;
  Matcher<D> matcher(fixed);

  FfdResultT<D> result;
  result.rmseBefore = ClosestPointRmseT<D>(moving, fixed);

  // Current deformed moving points, kept across levels.
  PointsT<D> deformed = moving;
  std::vector<int> fixedHints(static_cast<size_t>(n), -1);
  registration::Points deformed3(static_cast<size_t>(n));

  // Per moving point: weight q_i of its row in the data term and the
  // weighted sum b_i of its targets (cost = sum_i q_i |y_i|^2 - 2 b_i.y_i + const).
  std::vector<double> q(static_cast<size_t>(n));
  Dense b(n, D);
  auto match = [&](const PointsT<D>& y, double& cost) {
    const int n = static_cast<int>(y.size());
    q.assign(static_cast<size_t>(n), 0.0);
    b.setZero(n, D);
    fixedHints.resize(static_cast<size_t>(n), -1);
    deformed3.resize(static_cast<size_t>(n));
    cost = 0.0;
    if (useMovingToFixed)
    {
      const double alpha = 1.0 / n;
      for (int i = 0; i < n; ++i)
      {
        registration::ClosestPoint c = matcher.fixedLocator->Nearest(To3<D>(y[static_cast<size_t>(i)]),
          fixedHints[static_cast<size_t>(i)]);
        fixedHints[static_cast<size_t>(i)] = c.index;
        q[static_cast<size_t>(i)] += alpha;
        b.row(i) += alpha * fixed[static_cast<size_t>(c.index)].transpose();
        cost += alpha * c.squaredDistance;
      }
    }
    if (useFixedToMoving)
    {
      for (int i = 0; i < n; ++i)
      {
        deformed3[static_cast<size_t>(i)] = To3<D>(y[static_cast<size_t>(i)]);
      }
      registration::PointLocator movingLocator(deformed3);
      const double alpha = 1.0 / nf;
      int hint = -1;
      for (int j = 0; j < nf; ++j)
      {
        registration::ClosestPoint c = movingLocator.Nearest(matcher.fixed3[static_cast<size_t>(j)], hint);
        hint = c.index;
        q[static_cast<size_t>(c.index)] += alpha;
        b.row(c.index) += alpha * fixed[static_cast<size_t>(j)].transpose();
        cost += alpha * c.squaredDistance;
      }
    }
  };

  {
    const long long controls = MakeGrid<D>(moving, options.grid).NumberOfControlPoints();
    if (options.bendingWeight == 0.0 && options.membraneWeight == 0.0 && DisplacementWeight(options) == 0.0 &&
      n < controls)
    {
      throw std::invalid_argument("FFD: fewer moving points (" + std::to_string(n) + ") than control points (" +
        std::to_string(controls) + ") and no regularisation (bending, membrane and displacement weights 0): the "
        "deformation is undetermined; set a weight > 0 or a coarser grid");
    }
  }
  Vector boxLow;
  Vector boxHigh;
  BoundingBox<D>(moving, boxLow, boxHigh);
  int iterationsLeft = options.maximumIterations;
  BSplineGrid<D> previous;
  bool havePrevious = false;
  for (int level = 0; level < options.levels; ++level)
  {
    const int halvings = options.levels - 1 - level;
    // Coarser levels see every 2^halvings-th moving point: their few control
    // points need far fewer, and each point costs a closest-point query and
    // 4^D weights per product.
    const bool subsample = options.bendingWeight > 0.0 && options.correspondence == Correspondence::MovingToFixed;
    const size_t step = subsample ? static_cast<size_t>(1) << halvings : 1;
    PointsT<D> pts;
    for (size_t i = 0; i < moving.size(); i += step)
    {
      pts.push_back(moving[i]);
    }
    const int nl = static_cast<int>(pts.size());
    fixedHints.assign(static_cast<size_t>(nl), -1);
    BSplineGrid<D> grid = MakeGrid<D>(moving, halvings > 0 ? CoarserGrid<D>(options.grid, halvings) : options.grid);
    const long long controls = grid.NumberOfControlPoints();
    if (static_cast<double>(controls) > MaximumRegistrationControlPoints)
    {
      throw std::invalid_argument("FFD: a grid of " + std::to_string(controls) +
        " control points is too fine to register (limit " +
        std::to_string(static_cast<long long>(MaximumRegistrationControlPoints)) + "); use a coarser spacing");
    }
    const int m = static_cast<int>(controls);
    const int support = SupportSize<D>();

    // W: nl x m, the B-spline weights of each moving point's rest position.
    WeightRows<D> w;
    w.n = nl;
    w.m = m;
    w.index.resize(static_cast<size_t>(nl) * support);
    w.weight.resize(static_cast<size_t>(nl) * support);
    for (int i = 0; i < nl; ++i)
    {
      const size_t base = static_cast<size_t>(i) * support;
      if (!SupportRow<D>(grid, pts[static_cast<size_t>(i)], w.index.data() + base, w.weight.data() + base))
      {
        throw std::runtime_error("FFD: moving point " + std::to_string(i) + " is outside the control grid");
      }
    }

    // Scale of the data term: all moving points with weight 1/nl; the bending
    // Gram matrix is scaled to the same trace times the weight.
    const Eigen::VectorXd uniformQ = Eigen::VectorXd::Constant(nl, 1.0 / nl);
    const Eigen::VectorXd referenceDiagonal = w.Diagonal(uniformQ);
    const double traceA = referenceDiagonal.sum();
    // The regulariser: bending energy plus membrane energy, each scaled to
    // the data term's trace times its weight. "bending" below means both.
    const BendingOperator<D> bendingOperator(grid, 2);
    const BendingOperator<D> membraneOperator(grid, 1);
    const Eigen::VectorXd rawBendingDiagonal = bendingOperator.Diagonal();
    const Eigen::VectorXd rawMembraneDiagonal = membraneOperator.Diagonal();
    const double traceB = rawBendingDiagonal.sum();
    const double traceM = rawMembraneDiagonal.sum();
    const double bendingScale = traceB > 0 ? options.bendingWeight * traceA / traceB : 0.0;
    const double membraneScale = traceM > 0 ? options.membraneWeight * traceA / traceM : 0.0;
    // Tikhonov: weight times the data trace per control point on |c_j|^2.
    const double displacementScale = DisplacementWeight(options) * traceA / m;
    const Eigen::VectorXd bendingDiagonal =
      (bendingScale * rawBendingDiagonal + membraneScale * rawMembraneDiagonal).array() + displacementScale;
    const bool regularised = bendingScale > 0.0 || membraneScale > 0.0 || displacementScale > 0.0;
    auto bending = [&](const Dense& coefficients) -> Dense {
      Dense out = Dense::Zero(coefficients.rows(), D);
      if (bendingScale > 0.0)
      {
        out += bendingScale * bendingOperator.Apply(coefficients);
      }
      if (membraneScale > 0.0)
      {
        out += membraneScale * membraneOperator.Apply(coefficients);
      }
      if (displacementScale > 0.0)
      {
        out += displacementScale * coefficients;
      }
      return out;
    };
    // A tiny ridge keeps control points with no data and no bending defined (at zero).
    const double ridge = 1e-9 * traceA / m;

    Dense c = Dense::Zero(m, D);
    if (havePrevious)
    {
      // Coarse-to-fine: the finer grid starts from the quasi-interpolant of
      // the coarser field, c_j = (-u(x_j-1) + 8 u(x_j) - u(x_j+1)) / 6 per axis,
      // exact for cubic polynomials (de Boor, A Practical Guide to Splines, XII).
      const Eigen::Matrix<double, D, D> indexToPhysical = grid.direction * grid.spacing.asDiagonal();
      long long strideA = 1;
      std::array<long long, D> strides{};
      for (int a = 0; a < D; ++a)
      {
        strides[static_cast<size_t>(a)] = strideA;
        strideA *= grid.size[static_cast<size_t>(a)];
      }
      for (long long r = 0; r < m; ++r)
      {
        Vector index;
        for (int a = 0; a < D; ++a)
        {
          index[a] = static_cast<double>((r / strides[static_cast<size_t>(a)]) % grid.size[static_cast<size_t>(a)]);
        }
        c.row(r) = previous.Displacement(grid.origin + indexToPhysical * index).transpose();
      }
      for (int a = 0; a < D; ++a)
      {
        const long long st = strides[static_cast<size_t>(a)];
        const int size = grid.size[static_cast<size_t>(a)];
        Dense filtered = c;
        for (long long r = 0; r < m; ++r)
        {
          const int i = static_cast<int>((r / st) % size);
          if (i > 0 && i < size - 1)
          {
            filtered.row(r) = (8.0 * c.row(r) - c.row(r - st) - c.row(r + st)) / 6.0;
          }
        }
        c = filtered;
      }
      // The quasi-interpolant is exact only away from the coarse support's
      // border (the field is cut to zero outside it, as in ITK), so polish it
      // into the least-squares fit at the moving points, warm-started.
      Dense u(nl, D);
      for (int i = 0; i < nl; ++i)
      {
        u.row(i) = previous.Displacement(pts[static_cast<size_t>(i)]).transpose();
      }
      const double extra = ridge + 1e-6 * traceA / m;
      auto h = [&](const Dense& v) -> Dense {
        return w.Adjoint(uniformQ.asDiagonal() * w.Forward(v)) + bending(v) + extra * v;
      };
      const Dense rhs = w.Adjoint(uniformQ.asDiagonal() * u);
      const Eigen::VectorXd diagonal = (referenceDiagonal + bendingDiagonal).array() + extra;
      ConjugateGradient<Dense>(h, diagonal, rhs, c, 1e-4, 100);
    }

    auto deformedPoints = [&](const Dense& coefficients) {
      Dense disp = w.Forward(coefficients);
      PointsT<D> y(static_cast<size_t>(nl));
      for (int i = 0; i < nl; ++i)
      {
        y[static_cast<size_t>(i)] = pts[static_cast<size_t>(i)] + disp.row(i).transpose();
      }
      return y;
    };
    auto bendingEnergy = [&](const Dense& coefficients) {
      return regularised ? coefficients.cwiseProduct(bending(coefficients)).sum() : 0.0;
    };

    deformed = deformedPoints(c);
    double dataCost = 0.0;
    match(deformed, dataCost);
    double cost = dataCost + bendingEnergy(c);
    double lambda = options.damping;
    Dense rest(nl, D);
    for (int i = 0; i < nl; ++i)
    {
      rest.row(i) = pts[static_cast<size_t>(i)].transpose();
    }
    // Fold prevention: a step is accepted only if det(dT/dp) stays above the
    // floor on the check samples (or, when the level starts below it, does
    // not drop further); otherwise it is refused like a cost increase.
    auto gridMinimumJacobian = [&](const Dense& coefficients) {
      BSplineGrid<D> g = grid;
      g.coefficients.resize(static_cast<size_t>(D) * m);
      for (int a = 0; a < D; ++a)
      {
        for (int r = 0; r < m; ++r)
        {
          g.coefficients[static_cast<size_t>(a) * m + r] = coefficients(r, a);
        }
      }
      return MinimumJacobianDeterminant<D>(g, boxLow, boxHigh, options.jacobianSamples);
    };
    const bool checkFolds = options.jacobianFloor.has_value();
    double currentJacobian = checkFolds ? gridMinimumJacobian(c) : 1.0;
    bool levelConverged = false;
    const int levelBudget = iterationsLeft;
    int levelIterations = 0;
    while (levelIterations < levelBudget)
    {
      report((static_cast<double>(level) + static_cast<double>(levelIterations) / std::max(1, levelBudget)) /
          options.levels,
        "level " + std::to_string(level + 1) + " of " + std::to_string(options.levels));
      // H = W^T diag(q) W + bending + lambda (diag(W^T diag(q) W) + mu) + ridge,
      // applied matrix-free.
      const Eigen::Map<const Eigen::VectorXd> qv(q.data(), nl);
      const Eigen::VectorXd dataDiagonal = w.Diagonal(qv);
      const Eigen::VectorXd dampingDiagonal = lambda * (dataDiagonal.array() + 1e-3 * traceA / m).matrix();
      const Eigen::VectorXd extraDiagonal = dampingDiagonal.array() + ridge;
      auto h = [&](const Dense& v) -> Dense {
        return w.Adjoint(qv.asDiagonal() * w.Forward(v)) + bending(v) + extraDiagonal.asDiagonal() * v;
      };
      const Eigen::VectorXd diagonal = dataDiagonal + bendingDiagonal + extraDiagonal;
      // The damped Gauss-Newton step solves H c' = W^T (b - diag(q) X) + lambda D c,
      // the minimiser of the quadratic model plus lambda |c' - c|^2_D.
      Dense rhs = w.Adjoint(b - qv.asDiagonal() * rest);
      rhs += dampingDiagonal.asDiagonal() * c;
      Dense candidate = c;
      ConjugateGradient<Dense>(h, diagonal, rhs, candidate, 1e-2, 100);
      PointsT<D> candidatePoints = deformedPoints(candidate);
      // Keep the correspondences of the current state if the step is refused.
      std::vector<double> savedQ = q;
      Dense savedB = b;
      std::vector<int> savedHints = fixedHints;
      double candidateData = 0.0;
      match(candidatePoints, candidateData);
      const double candidateCost = candidateData + bendingEnergy(candidate);
      ++levelIterations;
      --iterationsLeft;
      bool accept = candidateCost <= cost;
      if (accept && checkFolds)
      {
        const double candidateJacobian = gridMinimumJacobian(candidate);
        accept = candidateJacobian >= std::min(*options.jacobianFloor, currentJacobian);
        if (accept)
        {
          currentJacobian = candidateJacobian;
        }
        else
        {
          ++result.foldRejections;
        }
      }
      if (accept)
      {
        const double change = cost - candidateCost;
        c = candidate;
        deformed = std::move(candidatePoints);
        cost = candidateCost;
        result.costs.push_back(cost);
        if (change <= options.relativeCostTolerance * std::max(cost + change, std::numeric_limits<double>::min()))
        {
          levelConverged = true;
          break;
        }
      }
      else
      {
        q = savedQ;
        b = savedB;
        fixedHints = savedHints;
        lambda = std::max(10.0 * lambda, 1e-3);
        result.costs.push_back(cost);
        if (lambda > 1e8)
        {
          levelConverged = true;
          break;
        }
      }
    }
    result.iterations += levelIterations;
    result.converged = levelConverged;

    grid.coefficients.assign(static_cast<size_t>(D) * m, 0.0);
    for (int a = 0; a < D; ++a)
    {
      for (int r = 0; r < m; ++r)
      {
        grid.coefficients[static_cast<size_t>(a) * m + r] = c(r, a);
      }
    }
    previous = grid;
    havePrevious = true;
  }

  result.grid = previous;
  deformed = TransformPoints<D>(result.grid, moving);
  result.rmseAfter = ClosestPointRmseT<D>(deformed, fixed);
  result.relativeRmseReduction =
    result.rmseBefore > 0 ? (result.rmseBefore - result.rmseAfter) / result.rmseBefore : 0.0;
  Vector low;
  Vector high;
  BoundingBox<D>(moving, low, high);
  result.minimumJacobianDeterminant =
    MinimumJacobianDeterminant<D>(result.grid, low, high, options.jacobianSamples);
  result.message = result.converged ? "converged: relative change of cost below " +
      Number(options.relativeCostTolerance)
                                    : "stopped after the maximum of " + std::to_string(options.maximumIterations) +
      " iterations";
  result.seconds = timer.Seconds();
  report(1.0, "done");
  return result;
}
} // namespace

template <int D>
long long BSplineGrid<D>::NumberOfControlPoints() const
{
  long long count = 1;
  for (int a = 0; a < D; ++a)
  {
    count *= std::max(0, this->size[a]);
  }
  return count;
}

template <int D>
void BSplineGrid<D>::Validate() const
{
  double count = 1;
  for (int a = 0; a < D; ++a)
  {
    if (this->size[a] < Order + 1)
    {
      throw std::invalid_argument("B-spline grid: size along axis " + std::to_string(a) + " is " +
        std::to_string(this->size[a]) + "; a cubic grid needs at least 4 control points per axis");
    }
    count *= this->size[a];
    if (!std::isfinite(this->spacing[a]) || this->spacing[a] <= 0)
    {
      throw std::invalid_argument("B-spline grid: spacing along axis " + std::to_string(a) +
        " is not a positive number (" + Number(this->spacing[a]) + ")");
    }
  }
  if (count > MaximumGridControlPoints)
  {
    throw std::invalid_argument("B-spline grid: too many control points (" + Number(count) + ", limit " +
      Number(MaximumGridControlPoints) + ")");
  }
  if (!this->origin.allFinite() || !this->direction.allFinite())
  {
    throw std::invalid_argument("B-spline grid: origin or direction is not finite");
  }
  if (std::fabs(this->direction.determinant()) < 1e-12)
  {
    throw std::invalid_argument("B-spline grid: the direction matrix is singular");
  }
  if (static_cast<double>(this->coefficients.size()) != D * count)
  {
    throw std::invalid_argument("B-spline grid: expected " + Number(D * count) + " coefficients, got " +
      std::to_string(this->coefficients.size()));
  }
  for (double v : this->coefficients)
  {
    if (!std::isfinite(v))
    {
      throw std::invalid_argument("B-spline grid: a coefficient is NaN or infinite");
    }
  }
}

template <int D>
typename BSplineGrid<D>::Vector BSplineGrid<D>::ContinuousIndex(const Vector& point) const
{
  const Matrix indexToPhysical = this->direction * this->spacing.asDiagonal();
  return indexToPhysical.inverse() * (point - this->origin);
}

template <int D>
bool BSplineGrid<D>::Inside(const Vector& point) const
{
  int start[D];
  double w[D][4];
  return this->NumberOfControlPoints() > 0 && SupportWeights<D>(*this, point, start, w, nullptr);
}

template <int D>
typename BSplineGrid<D>::Vector BSplineGrid<D>::Displacement(const Vector& point) const
{
  Vector u = Vector::Zero();
  const long long count = this->NumberOfControlPoints();
  if (count == 0 || this->coefficients.size() != static_cast<size_t>(D * count))
  {
    return u;
  }
  int indices[SupportSize<D>()];
  double weights[SupportSize<D>()];
  if (!SupportRow<D>(*this, point, indices, weights))
  {
    return u;
  }
  for (int s = 0; s < SupportSize<D>(); ++s)
  {
    for (int a = 0; a < D; ++a)
    {
      u[a] += weights[s] * this->coefficients[static_cast<size_t>(a * count + indices[s])];
    }
  }
  return u;
}

template <int D>
typename BSplineGrid<D>::Matrix BSplineGrid<D>::TransformJacobian(const Vector& point) const
{
  Matrix jacobian = Matrix::Identity();
  const long long count = this->NumberOfControlPoints();
  if (count == 0 || this->coefficients.size() != static_cast<size_t>(D * count))
  {
    return jacobian;
  }
  int start[D];
  double w[D][4];
  double dw[D][4];
  if (!SupportWeights<D>(*this, point, start, w, dw))
  {
    return jacobian;
  }
  Matrix dIndex = Matrix::Zero(); // d u_m / d index_a
  const int nodes = D == 3 ? 64 : 16;
  for (int s = 0; s < nodes; ++s)
  {
    const int off[3] = { s % 4, (s / 4) % 4, s / 16 };
    long long linear = 0;
    long long stride = 1;
    double g[D];
    for (int a = 0; a < D; ++a)
    {
      linear += (start[a] + off[a]) * stride;
      stride *= this->size[a];
      double v = 1.0;
      for (int b = 0; b < D; ++b)
      {
        v *= (a == b ? dw[b][off[b]] : w[b][off[b]]);
      }
      g[a] = v;
    }
    for (int m = 0; m < D; ++m)
    {
      const double coefficient = this->coefficients[static_cast<size_t>(m * count + linear)];
      for (int a = 0; a < D; ++a)
      {
        dIndex(m, a) += g[a] * coefficient;
      }
    }
  }
  const Matrix physicalToIndex = (this->direction * this->spacing.asDiagonal()).inverse();
  return jacobian + dIndex * physicalToIndex;
}

template <int D>
BSplineGrid<D> MakeGrid(const PointsT<D>& points, const GridOptions& options)
{
  RequirePoints<D>(points, "moving");
  using Vector = Eigen::Matrix<double, D, 1>;
  Vector low;
  Vector high;
  BoundingBox<D>(points, low, high);
  const Vector extent = high - low;
  const double largest = extent.maxCoeff();
  for (int a = 0; a < D; ++a)
  {
    if (!(extent[a] > 1e-6 * largest) || !(largest > 0))
    {
      throw std::invalid_argument("FFD: the moving point set is flat (extent " + Number(extent[a]) +
        " mm along axis " + std::to_string(a) + "); a " + std::to_string(D) + "-D grid needs extent on every axis");
    }
  }
  if (!(options.margin >= 0.0) || options.margin > 10.0)
  {
    throw std::invalid_argument("FFD: option margin must be in [0, 10] spacings, got " + Number(options.margin));
  }
  BSplineGrid<D> grid;
  for (int a = 0; a < D; ++a)
  {
    double spacing = 0.0;
    int cells = 0;
    if (options.controlPoints)
    {
      if (*options.controlPoints < Order + 1 || *options.controlPoints > 10000)
      {
        throw std::invalid_argument("FFD: option controlPoints must be in 4..10000, got " +
          std::to_string(*options.controlPoints));
      }
      cells = *options.controlPoints - Order;
      // cells * s = extent + 2 margin s
      spacing = extent[a] / (cells - 2.0 * options.margin);
      if (!(spacing > 0))
      {
        spacing = extent[a] / cells;
      }
    }
    else
    {
      if (options.spacing)
      {
        spacing = *options.spacing;
        if (!(spacing > 0) || !std::isfinite(spacing))
        {
          throw std::invalid_argument("FFD: option spacing must be a positive distance in mm, got " + Number(spacing));
        }
      }
      else
      {
        if (!(options.gridFraction >= 1.0) || !std::isfinite(options.gridFraction) || options.gridFraction > 10000)
        {
          throw std::invalid_argument("FFD: option gridFraction must be in [1, 10000], got " +
            Number(options.gridFraction));
        }
        spacing = extent[a] / options.gridFraction;
      }
      const double needed = extent[a] / spacing + 2.0 * options.margin;
      if (needed > 1e6)
      {
        throw std::invalid_argument("FFD: spacing " + Number(spacing) + " mm is too fine for an extent of " +
          Number(extent[a]) + " mm (too many control points)");
      }
      cells = std::max(1, static_cast<int>(std::ceil(needed - 1e-9)));
    }
    // Centre the covered region [o + s, o + (cells + 1) s] on the box.
    const double centre = 0.5 * (low[a] + high[a]);
    grid.size[static_cast<size_t>(a)] = cells + Order;
    grid.spacing[a] = spacing;
    grid.origin[a] = centre - 0.5 * cells * spacing - spacing;
  }
  const double count = static_cast<double>(grid.NumberOfControlPoints());
  if (count > MaximumGridControlPoints)
  {
    throw std::invalid_argument("FFD: too many control points (" + Number(count) + ", limit " +
      Number(MaximumGridControlPoints) + ")");
  }
  grid.coefficients.assign(static_cast<size_t>(D * grid.NumberOfControlPoints()), 0.0);
  return grid;
}

template <int D>
double MinimumJacobianDeterminant(const BSplineGrid<D>& grid, const Eigen::Matrix<double, D, 1>& low,
  const Eigen::Matrix<double, D, 1>& high, int samples)
{
  if (samples < 2)
  {
    throw std::invalid_argument("FFD: Jacobian check needs at least 2 samples per axis, got " + std::to_string(samples));
  }
  double minimum = std::numeric_limits<double>::infinity();
  long long total = 1;
  for (int a = 0; a < D; ++a)
  {
    total *= samples;
  }
  for (long long s = 0; s < total; ++s)
  {
    Eigen::Matrix<double, D, 1> p;
    long long rest = s;
    for (int a = 0; a < D; ++a)
    {
      const double t = static_cast<double>(rest % samples) / (samples - 1);
      rest /= samples;
      p[a] = low[a] + t * (high[a] - low[a]);
    }
    minimum = std::min(minimum, grid.TransformJacobian(p).determinant());
  }
  return minimum;
}

template <int D>
double BendingEnergy(const BSplineGrid<D>& grid)
{
  grid.Validate();
  const BendingOperator<D> bending(grid);
  const long long m = bending.count;
  Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::RowMajor> c(m, D);
  for (int a = 0; a < D; ++a)
  {
    for (long long r = 0; r < m; ++r)
    {
      c(r, a) = grid.coefficients[static_cast<size_t>(a * m + r)];
    }
  }
  return c.cwiseProduct(bending.Apply(c)).sum();
}

template <int D>
PointsT<D> TransformPoints(const BSplineGrid<D>& grid, const PointsT<D>& points)
{
  PointsT<D> out;
  out.reserve(points.size());
  for (const auto& p : points)
  {
    out.push_back(grid.Transform(p));
  }
  return out;
}

FfdResult RegisterFfd(const Points3& moving, const Points3& fixed, const FfdOptions& options)
{
  return RegisterFfdT<3>(moving, fixed, options);
}

FfdResult2 RegisterFfd(const Points2& moving, const Points2& fixed, const FfdOptions& options)
{
  return RegisterFfdT<2>(moving, fixed, options);
}

double ClosestPointRmse(const Points3& from, const Points3& to)
{
  return ClosestPointRmseT<3>(from, to);
}

double ClosestPointRmse(const Points2& from, const Points2& to)
{
  return ClosestPointRmseT<2>(from, to);
}

std::string ToString(Correspondence correspondence)
{
  switch (correspondence)
  {
    case Correspondence::MovingToFixed:
      return "moving-to-fixed";
    case Correspondence::FixedToMoving:
      return "fixed-to-moving";
    case Correspondence::Symmetric:
      return "symmetric";
  }
  return "unknown";
}

template struct BSplineGrid<2>;
template struct BSplineGrid<3>;
template BSplineGrid<2> MakeGrid<2>(const PointsT<2>&, const GridOptions&);
template BSplineGrid<3> MakeGrid<3>(const PointsT<3>&, const GridOptions&);
template double MinimumJacobianDeterminant<2>(
  const BSplineGrid<2>&, const Eigen::Vector2d&, const Eigen::Vector2d&, int);
template double MinimumJacobianDeterminant<3>(
  const BSplineGrid<3>&, const Eigen::Vector3d&, const Eigen::Vector3d&, int);
template double BendingEnergy<2>(const BSplineGrid<2>&);
template double BendingEnergy<3>(const BSplineGrid<3>&);
template PointsT<2> TransformPoints<2>(const BSplineGrid<2>&, const PointsT<2>&);
template PointsT<3> TransformPoints<3>(const BSplineGrid<3>&, const PointsT<3>&);

} // namespace lapnav::deformable
