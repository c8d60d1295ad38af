// B-spline FFD against known answers: a deformation made with the same grid
// is recovered; equal clouds give the identity; the field agrees with ITK's
// itk::BSplineTransform; the bending energy matches closed forms; bad input
// is refused with a message naming the problem.
#include "DeformationSimulation.h"
#include "FreeFormDeformation.h"

// The system Eigen first: ITK 5.2's headers include their own copy
// (itkeigen), whose Geometry module does not compile on Eigen 3.4's Core.
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <itkBSplineTransform.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace def = lapnav::deformable;

namespace
{
// A regular lattice: no aperture problem, and closest points are the true
// ones while displacements stay below half the lattice step.
def::Points3 Lattice3(int n, double step, const Eigen::Vector3d& origin = Eigen::Vector3d::Zero())
{
  def::Points3 points;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        points.push_back(origin + step * Eigen::Vector3d(i, j, 0.8 * k));
  return points;
}

def::Points2 Lattice2(int n, double step)
{
  def::Points2 points;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      points.emplace_back(step * i, step * 0.7 * j);
  return points;
}

// Random smooth coefficients of at most `amplitude` mm on the grid.
template <int D>
def::BSplineGrid<D> RandomField(def::BSplineGrid<D> grid, double amplitude, unsigned seed)
{
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> uniform(-amplitude, amplitude);
  for (double& c : grid.coefficients)
    c = uniform(random);
  return grid;
}

template <int D>
double MaximumError(const def::BSplineGrid<D>& estimated, const def::BSplineGrid<D>& truth, const def::PointsT<D>& points)
{
  double worst = 0;
  for (const auto& p : points)
    worst = std::max(worst, (estimated.Transform(p) - truth.Transform(p)).norm());
  return worst;
}

template <int D>
double MeanError(const def::BSplineGrid<D>& estimated, const def::BSplineGrid<D>& truth, const def::PointsT<D>& points)
{
  double sum = 0;
  for (const auto& p : points)
    sum += (estimated.Transform(p) - truth.Transform(p)).norm();
  return sum / points.size();
}

// Random coefficients at every node make a field far rougher than an organ's
// (the defaults' bending, membrane and displacement prior is for those), so
// the recovery tests use light regularisation: they measure the fit, not the prior.
def::FfdOptions LightRegularisation()
{
  def::FfdOptions options;
  options.bendingWeight = 0.01;
  options.membraneWeight = 0.0;
  options.displacementWeight = 0.0;
  return options;
}
} // namespace

TEST(FreeFormDeformation, GridFollowsItkSupportRule)
{
  // Extent 30 x 24 x 18 mm, spacing extent/15: the covered box must lie in
  // [1, size - 2) in index units, one node below and two above.
  def::Points3 box = { { 0, 0, 0 }, { 30, 24, 18 } };
  def::GridOptions options;
  const def::BSplineGrid3 grid = def::MakeGrid<3>(box, options);
  for (int a = 0; a < 3; ++a)
  {
    EXPECT_NEAR(grid.spacing[a], (a == 0 ? 30.0 : a == 1 ? 24.0 : 18.0) / 15.0, 1e-12);
    EXPECT_EQ(grid.size[a], 16 + 3) << "15 cells plus half a spacing of margin each side is 16 cells";
    const Eigen::Vector3d low = grid.ContinuousIndex(box[0]);
    const Eigen::Vector3d high = grid.ContinuousIndex(box[1]);
    EXPECT_GE(low[a], 1.0);
    EXPECT_LT(high[a], grid.size[a] - 2.0);
  }
  EXPECT_TRUE(grid.Inside(box[0]));
  EXPECT_TRUE(grid.Inside(box[1]));
  EXPECT_FALSE(grid.Inside(Eigen::Vector3d(-10, 0, 0)));

  def::GridOptions counts;
  counts.controlPoints = 6;
  const def::BSplineGrid3 coarse = def::MakeGrid<3>(box, counts);
  for (int a = 0; a < 3; ++a)
    EXPECT_EQ(coarse.size[a], 6);
  def::GridOptions mm;
  mm.spacing = 5.0;
  const def::BSplineGrid3 fine = def::MakeGrid<3>(box, mm);
  EXPECT_DOUBLE_EQ(fine.spacing[0], 5.0);
  EXPECT_EQ(fine.size[0], 7 + 3); // ceil(30/5 + 0.5) = 7 cells
}

TEST(FreeFormDeformation, AgreesWithItkBSplineTransform)
{
  // An oblique, anisotropic grid with random coefficients, evaluated at
  // points inside, on the support boundary and outside.
  def::BSplineGrid3 grid;
  grid.size = { 7, 6, 8 };
  grid.origin = Eigen::Vector3d(-12.5, 3.0, 40.0);
  grid.spacing = Eigen::Vector3d(4.0, 5.5, 3.25);
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  grid.direction = rotation;
  grid.coefficients.assign(3 * 7 * 6 * 8, 0.0);
  grid = RandomField<3>(grid, 3.0, 7);

  using BSpline = itk::BSplineTransform<double, 3, 3>;
  auto itk = BSpline::New();
  BSpline::FixedParametersType fixed(18);
  for (int a = 0; a < 3; ++a)
  {
    fixed[a] = grid.size[a];
    fixed[3 + a] = grid.origin[a];
    fixed[6 + a] = grid.spacing[a];
    for (int b = 0; b < 3; ++b)
      fixed[9 + 3 * a + b] = grid.direction(a, b);
  }
  itk->SetFixedParameters(fixed);
  BSpline::ParametersType parameters(static_cast<unsigned>(grid.coefficients.size()));
  for (size_t i = 0; i < grid.coefficients.size(); ++i)
    parameters[static_cast<unsigned>(i)] = grid.coefficients[i];
  itk->SetParametersByValue(parameters);

  std::mt19937_64 random(3);
  std::uniform_real_distribution<double> index(0.0, 1.0);
  int inside = 0;
  for (int t = 0; t < 3000; ++t)
  {
    // Continuous indices from -0.5 to size - 0.5: covers outside, both limits and inside.
    Eigen::Vector3d c;
    for (int a = 0; a < 3; ++a)
      c[a] = -0.5 + index(random) * grid.size[a];
    // Just inside the support limits (exactly on them, the two index maps'
    // rounding decides, and the field is discontinuous there by ITK's rule).
    const double in = 1e-7;
    if (t < 8)
      c = Eigen::Vector3d(t % 2 ? 1.0 + in : grid.size[0] - 2.0 - in, t % 4 < 2 ? 1.0 + in : grid.size[1] - 2.0 - in,
        t < 4 ? 1.0 + in : 5.0);
    const Eigen::Vector3d p = grid.origin + grid.direction * grid.spacing.asDiagonal() * c;
    BSpline::InputPointType q;
    for (int a = 0; a < 3; ++a)
      q[a] = p[a];
    const BSpline::OutputPointType r = itk->TransformPoint(q);
    const Eigen::Vector3d ours = grid.Transform(p);
    for (int a = 0; a < 3; ++a)
      ASSERT_NEAR(ours[a], r[a], 1e-9) << "at continuous index " << c.transpose();
    inside += grid.Inside(p) ? 1 : 0;
  }
  EXPECT_GT(inside, 500);
  EXPECT_LT(inside, 2900);
}

TEST(FreeFormDeformation, JacobianMatchesFiniteDifferences)
{
  const def::Points3 lattice = Lattice3(6, 5.0);
  const def::BSplineGrid3 grid = RandomField<3>(def::MakeGrid<3>(lattice, {}), 2.0, 11);
  const Eigen::Vector3d p(11.3, 12.1, 9.7);
  const Eigen::Matrix3d j = grid.TransformJacobian(p);
  const double h = 1e-5;
  for (int c = 0; c < 3; ++c)
  {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(c) * h;
    const Eigen::Vector3d fd = (grid.Transform(p + e) - grid.Transform(p - e)) / (2 * h);
    for (int r = 0; r < 3; ++r)
      EXPECT_NEAR(j(r, c), fd[r], 1e-7);
  }
}

TEST(FreeFormDeformation, BendingEnergyClosedForms)
{
  const def::Points3 box = { { 0, 0, 0 }, { 20, 16, 12 } };
  def::GridOptions options;
  options.gridFraction = 4;
  def::BSplineGrid3 grid = def::MakeGrid<3>(box, options);
  const long long n = grid.NumberOfControlPoints();
  // Cubic B-splines reproduce polynomials up to degree 2: coefficient j gives
  // the linear function t, j^2 - 1/3 gives t^2 (t = continuous index).
  auto fill = [&](auto f) {
    for (int k = 0; k < grid.size[2]; ++k)
      for (int j = 0; j < grid.size[1]; ++j)
        for (int i = 0; i < grid.size[0]; ++i)
        {
          const long long q = i + grid.size[0] * (j + grid.size[1] * static_cast<long long>(k));
          const Eigen::Vector3d value = f(i, j, k);
          for (int a = 0; a < 3; ++a)
            grid.coefficients[static_cast<size_t>(a * n + q)] = value[a];
        }
  };
  fill([](int i, int j, int k) { return Eigen::Vector3d(0.3 * i - 0.1 * j + 2, 0.2 * k, 0.05 * i + 0.4 * j); });
  EXPECT_NEAR(def::BendingEnergy<3>(grid), 0.0, 1e-9) << "an affine field does not bend";
  // u_x = x'^2 with x' = s_x t: d2u/dx2 = 2 everywhere, energy 4 V over the support.
  const double s = grid.spacing[0];
  fill([&](int i, int, int) { return Eigen::Vector3d(s * s * (i * i - 1.0 / 3.0), 0, 0); });
  const Eigen::Vector3d p = grid.origin + grid.spacing.cwiseProduct(Eigen::Vector3d(2.5, 2.0, 2.0));
  const double x = (p[0] - grid.origin[0]);
  EXPECT_NEAR(grid.Displacement(p)[0], x * x, 1e-9) << "quadratic reproduced";
  double volume = 1.0;
  for (int a = 0; a < 3; ++a)
    volume *= (grid.size[a] - 3) * grid.spacing[a];
  EXPECT_NEAR(def::BendingEnergy<3>(grid), 4.0 * volume, 1e-6 * volume);
}

TEST(FreeFormDeformation, RecoversKnownDeformation3D)
{
  const def::Points3 moving = Lattice3(12, 4.0);
  def::FfdOptions options = LightRegularisation();
  options.relativeCostTolerance = 1e-6; // run to convergence: the answer is exact
  const def::BSplineGrid3 truth = RandomField<3>(def::MakeGrid<3>(moving, options.grid), 1.5, 21);
  const def::Points3 fixed = def::TransformPoints<3>(truth, moving);
  const def::FfdResult result = def::RegisterFfd(moving, fixed, options);
  EXPECT_LT(MaximumError<3>(result.grid, truth, moving), 0.1) << "true TRE at every point below 0.1 mm";
  EXPECT_LT(result.rmseAfter, 0.05);
  EXPECT_GT(result.rmseBefore, 0.4);
  EXPECT_GT(result.relativeRmseReduction, 0.9);
  EXPECT_GT(result.minimumJacobianDeterminant, 0.0);
  EXPECT_TRUE(result.converged) << result.message;
  EXPECT_EQ(result.grid.size, truth.size);
}

TEST(FreeFormDeformation, RecoversKnownDeformationCoarseToFine)
{
  const def::Points3 moving = Lattice3(12, 4.0);
  def::FfdOptions options = LightRegularisation();
  options.levels = 2;
  const def::BSplineGrid3 truth = RandomField<3>(def::MakeGrid<3>(moving, options.grid), 1.5, 22);
  const def::Points3 fixed = def::TransformPoints<3>(truth, moving);
  const def::FfdResult result = def::RegisterFfd(moving, fixed, options);
  EXPECT_LT(MaximumError<3>(result.grid, truth, moving), 0.1);
}

TEST(FreeFormDeformation, RecoversKnownDeformation2D)
{
  const def::Points2 moving = Lattice2(30, 2.0);
  def::FfdOptions options = LightRegularisation();
  options.relativeCostTolerance = 1e-6;
  const def::BSplineGrid2 truth = RandomField<2>(def::MakeGrid<2>(moving, options.grid), 0.8, 5);
  const def::Points2 fixed = def::TransformPoints<2>(truth, moving);
  const def::FfdResult2 result = def::RegisterFfd(moving, fixed, options);
  EXPECT_LT(MaximumError<2>(result.grid, truth, moving), 0.1);
  EXPECT_GT(result.relativeRmseReduction, 0.9);
}

TEST(FreeFormDeformation, SymmetricCostRecoversKnownDeformation)
{
  const def::Points3 moving = Lattice3(10, 4.0);
  def::FfdOptions options = LightRegularisation();
  options.correspondence = def::Correspondence::Symmetric;
  const def::BSplineGrid3 truth = RandomField<3>(def::MakeGrid<3>(moving, options.grid), 1.2, 23);
  const def::FfdResult result = def::RegisterFfd(moving, def::TransformPoints<3>(truth, moving), options);
  EXPECT_LT(MaximumError<3>(result.grid, truth, moving), 0.1);
}

TEST(FreeFormDeformation, EqualCloudsGiveIdentity)
{
  const def::Points3 points = Lattice3(8, 3.0);
  for (auto correspondence :
    { def::Correspondence::MovingToFixed, def::Correspondence::FixedToMoving, def::Correspondence::Symmetric })
  {
    def::FfdOptions options;
    options.correspondence = correspondence;
    const def::FfdResult result = def::RegisterFfd(points, points, options);
    for (double c : result.grid.coefficients)
      ASSERT_NEAR(c, 0.0, 1e-12) << def::ToString(correspondence);
    EXPECT_EQ(result.rmseBefore, 0.0);
    EXPECT_EQ(result.rmseAfter, 0.0);
    EXPECT_TRUE(result.converged);
    EXPECT_LE(result.iterations, options.levels) << "one step per coarse-to-fine level";
    EXPECT_NEAR(result.minimumJacobianDeterminant, 1.0, 1e-12);
  }
}

TEST(FreeFormDeformation, PartialViewStaysSmoothWhereThereIsNoData)
{
  // Only the half x < 20 of the deformed lattice is seen; fixed-to-moving
  // pulls the seen half, the bending energy carries the rest smoothly.
  const def::Points3 moving = Lattice3(11, 4.0);
  def::FfdOptions options;
  options.correspondence = def::Correspondence::FixedToMoving;
  const def::BSplineGrid3 truth = RandomField<3>(def::MakeGrid<3>(moving, options.grid), 1.0, 31);
  def::Points3 seen;
  def::Points3 seenRest;
  for (const auto& p : moving)
    if (p.x() < 20.0)
    {
      seen.push_back(truth.Transform(p));
      seenRest.push_back(p);
    }
  const def::FfdResult result = def::RegisterFfd(moving, seen, options);
  EXPECT_LT(MeanError<3>(result.grid, truth, seenRest), 0.15) << "the seen half is recovered";
  EXPECT_GT(result.minimumJacobianDeterminant, 0.5) << "no fold where there is no data";
}

TEST(FreeFormDeformation, CancelledByProgress)
{
  const def::Points3 moving = Lattice3(6, 4.0);
  def::FfdOptions options;
  int calls = 0;
  options.progress = [&](double, const std::string&) { return ++calls < 2; };
  const def::BSplineGrid3 truth = RandomField<3>(def::MakeGrid<3>(moving, options.grid), 1.0, 1);
  try
  {
    def::RegisterFfd(moving, def::TransformPoints<3>(truth, moving), options);
    FAIL() << "expected cancellation";
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("cancelled"), std::string::npos);
  }
}

struct BadInput
{
  const char* name;
  def::Points3 moving;
  def::Points3 fixed;
  def::FfdOptions options;
  const char* phrase;
};

TEST(FreeFormDeformation, BadInputIsRefused)
{
  const def::Points3 good = Lattice3(5, 4.0);
  def::Points3 withNan = good;
  withNan[3].y() = std::nan("");
  def::Points3 flat;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i)
      flat.emplace_back(i, j, 7.0);
  def::FfdOptions noBending;
  noBending.bendingWeight = 0.0;
  noBending.membraneWeight = 0.0;
  noBending.displacementWeight = 0.0;
  def::FfdOptions negativeMembrane;
  negativeMembrane.membraneWeight = -0.5;
  def::FfdOptions nanDisplacement;
  nanDisplacement.displacementWeight = std::nan("");
  def::FfdOptions negativeBending;
  negativeBending.bendingWeight = -1;
  def::FfdOptions badLevels;
  badLevels.levels = 0;
  def::FfdOptions badFraction;
  badFraction.grid.gridFraction = 0.0;
  def::FfdOptions badCount;
  badCount.grid.controlPoints = 3;
  def::FfdOptions tooFine;
  tooFine.grid.spacing = 1e-4;
  const std::vector<BadInput> cases = {
    { "empty moving", {}, good, {}, "moving point set is empty" },
    { "empty fixed", good, {}, {}, "fixed point set is empty" },
    { "NaN moving", withNan, good, {}, "NaN or infinite" },
    { "NaN fixed", good, withNan, {}, "NaN or infinite" },
    { "flat cloud", flat, flat, {}, "flat" },
    { "fewer points than control points", good, good, noBending, "fewer moving points (125) than control points" },
    { "negative bending", good, good, negativeBending, "bendingWeight" },
    { "negative membrane", good, good, negativeMembrane, "membraneWeight must be a finite number >= 0, got -0.5" },
    { "NaN displacement", good, good, nanDisplacement, "displacementWeight must be a finite number >= 0" },
    { "levels", good, good, badLevels, "levels" },
    { "grid fraction", good, good, badFraction, "gridFraction" },
    { "control points", good, good, badCount, "controlPoints must be in 4..10000, got 3" },
    { "spacing too fine", good, good, tooFine, "too many control points" },
  };
  for (const auto& c : cases)
  {
    try
    {
      def::RegisterFfd(c.moving, c.fixed, c.options);
      ADD_FAILURE() << c.name << ": no exception";
    }
    catch (const std::invalid_argument& e)
    {
      EXPECT_NE(std::string(e.what()).find(c.phrase), std::string::npos) << c.name << ": " << e.what();
    }
  }
}

TEST(DeformationSimulation, GaussianBumpAndOutline)
{
  def::GaussianDeformation<3> bump;
  bump.centre = Eigen::Vector3d(1, 2, 3);
  bump.displacement = Eigen::Vector3d(0, 0, -8);
  bump.sigma = 15;
  EXPECT_NEAR((bump.Apply(bump.centre) - Eigen::Vector3d(1, 2, -5)).norm(), 0.0, 1e-12);
  // One sigma away: exp(-1/2) of the depth.
  EXPECT_NEAR(bump.Apply(Eigen::Vector3d(16, 2, 3)).z(), 3 - 8 * std::exp(-0.5), 1e-12);

  // A 20 x 10 rectangle of two triangles: its outline pixels lie within one
  // pixel of the rectangle's border.
  const def::Points3 vertices = { { 0, 0, 0 }, { 20, 0, 0 }, { 20, 10, 0 }, { 0, 10, 0 } };
  const std::vector<std::array<int, 3>> triangles = { { 0, 1, 2 }, { 0, 2, 3 } };
  const def::Points2 outline =
    def::ProjectedBoundary(vertices, triangles, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.5);
  ASSERT_GT(outline.size(), 100u);
  for (const auto& p : outline)
  {
    const double border = std::min({ std::fabs(p.x()), std::fabs(p.x() - 20), std::fabs(p.y()), std::fabs(p.y() - 10) });
    EXPECT_LT(border, 0.5 + 1e-9);
  }
  const def::Points2 normals = def::OutlineNormals(outline);
  for (size_t i = 0; i < outline.size(); ++i)
  {
    if (std::fabs(outline[i].x() - 10) < 5 && outline[i].y() > 9)
    {
      EXPECT_GT(normals[i].y(), 0.9) << "top edge normal points up";
    }
  }
  const std::vector<int> spread = def::SpreadLocations<2>(outline, 4);
  for (size_t a = 0; a < spread.size(); ++a)
    for (size_t b = a + 1; b < spread.size(); ++b)
      EXPECT_GT((outline[static_cast<size_t>(spread[a])] - outline[static_cast<size_t>(spread[b])]).norm(), 9.0);
}
