// bench_deformation: the deformation benchmark (the FFD thesis's E1-E4).
// The kidney model (../shared/data/sksvtk_kidney/kidney.vtk) is deformed at
// 10 well-spread surface locations with 6 levels L1-L6 of a smooth, local,
// tool-like indentation (even locations: along the inward normal) or push
// (odd locations: inward and 45 degrees sideways), a Gaussian bump of sigma
// 15 mm and depth 2, 4, 6, 8, 10, 12 mm. The fixed cloud is the deformed
// surface, so the true correspondence is known: the benchmark reports the
// closest-point RMSE reduction -dRMSE (the thesis's metric) and the true
// TRE at the vertices and at internal targets. FFD and rigid ICP run on
// every case; per level it prints medians and the Wilcoxon signed-rank test
// of FFD against ICP, the minimum Jacobian determinant and the share of
// folded cases; then 2-D (the projected outline), a partial noisy view (with
// the true TRE over the seen and the unseen vertices apart), E1 (grid
// spacing), E3 (what each fold-prevention option costs), E2 (iterations)
// and the anchor (with its own fold check): ITK's own
// B-spline registration of the point sets (itk::BSplineTransform,
// EuclideanDistancePointSetToPointSetMetricv4, LBFGSOptimizerv4) on the same
// grid, with our time and -dRMSE as ratios to it.
#include "DeformationSimulation.h"
#include "FreeFormDeformation.h"

#include "ClosestPointLocators.h"
#include "HiddenSurfaceRemoval.h"
#include "IterativeClosestPoint.h"
#include "RegistrationTestData.h"

#include "Statistics.h"

#include "OffScreenPicture.h"

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkLookupTable.h>
#include <vtkPointData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <itkBSplineTransform.h>
#include <itkEuclideanDistancePointSetToPointSetMetricv4.h>
#include <itkLBFGSOptimizerv4.h>
#include <itkPointSet.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <thread>

namespace def = lapnav::deformable;
namespace reg = lapnav::registration;
namespace met = lapnav::metrics;

namespace
{
constexpr int Locations = 10;
constexpr double Sigma = 15.0; // mm

double Seconds(const std::function<void()>& work)
{
  const auto start = std::chrono::steady_clock::now();
  work();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

template <int D>
double MeanDistance(const def::PointsT<D>& a, const def::PointsT<D>& b)
{
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i)
  {
    sum += (a[i] - b[i]).norm();
  }
  return sum / static_cast<double>(a.size());
}

template <int D>
struct Case
{
  int location = 0;
  int level = 0;
  def::PointsT<D> moving;       ///< model vertices (rest)
  def::PointsT<D> fixed;        ///< the registration's fixed cloud
  def::PointsT<D> trueVertices; ///< deformed model vertices (truth)
  def::PointsT<D> targets;      ///< internal targets (rest)
  def::PointsT<D> trueTargets;
  std::vector<char> covered; ///< per vertex: seen by the fixed cloud (partial views only)
};

template <int D>
struct Outcome
{
  double reduction = 0.0;   ///< -dRMSE
  double rmseBefore = 0.0;
  double rmseAfter = 0.0;
  double treBefore = 0.0;   ///< mean true TRE at the vertices, mm
  double treAfter = 0.0;
  double targetBefore = 0.0; ///< mean true TRE at the internal targets, mm
  double targetAfter = 0.0;
  double seconds = 0.0;
  double minimumJacobian = 1.0;
  int iterations = 0;
  // Partial views: mean true vertex TRE over the covered (seen) and the
  // uncovered vertices, before and after.
  double coveredBefore = 0.0;
  double coveredAfter = 0.0;
  double uncoveredBefore = 0.0;
  double uncoveredAfter = 0.0;
};

template <int D>
double MaskedMeanDistance(const def::PointsT<D>& a, const def::PointsT<D>& b, const std::vector<char>& mask, char want)
{
  double sum = 0.0;
  int count = 0;
  for (size_t i = 0; i < a.size(); ++i)
  {
    if (mask[i] == want)
    {
      sum += (a[i] - b[i]).norm();
      ++count;
    }
  }
  return count > 0 ? sum / count : 0.0;
}

template <int D>
Outcome<D> Evaluate(const Case<D>& c, const std::function<def::PointsT<D>(const def::PointsT<D>&)>& map,
  double seconds)
{
  Outcome<D> o;
  o.seconds = seconds;
  o.rmseBefore = def::ClosestPointRmse(c.moving, c.fixed);
  o.rmseAfter = def::ClosestPointRmse(map(c.moving), c.fixed);
  o.reduction = (o.rmseBefore - o.rmseAfter) / o.rmseBefore;
  o.treBefore = MeanDistance<D>(c.moving, c.trueVertices);
  o.treAfter = MeanDistance<D>(map(c.moving), c.trueVertices);
  o.targetBefore = MeanDistance<D>(c.targets, c.trueTargets);
  o.targetAfter = MeanDistance<D>(map(c.targets), c.trueTargets);
  if (!c.covered.empty())
  {
    const def::PointsT<D> after = map(c.moving);
    o.coveredBefore = MaskedMeanDistance<D>(c.moving, c.trueVertices, c.covered, 1);
    o.coveredAfter = MaskedMeanDistance<D>(after, c.trueVertices, c.covered, 1);
    o.uncoveredBefore = MaskedMeanDistance<D>(c.moving, c.trueVertices, c.covered, 0);
    o.uncoveredAfter = MaskedMeanDistance<D>(after, c.trueVertices, c.covered, 0);
  }
  return o;
}

template <int D>
Outcome<D> RunFfd(const Case<D>& c, const def::FfdOptions& options)
{
  def::FfdResultT<D> result;
  const double seconds = Seconds([&] { result = def::RegisterFfd(c.moving, c.fixed, options); });
  Outcome<D> o = Evaluate<D>(c, [&](const def::PointsT<D>& p) { return def::TransformPoints<D>(result.grid, p); },
    seconds);
  o.minimumJacobian = result.minimumJacobianDeterminant;
  o.iterations = result.iterations;
  return o;
}

template <int D>
Outcome<D> RunIcp(const Case<D>& c)
{
  reg::Points moving3;
  reg::Surface fixed3;
  for (const auto& p : c.moving)
  {
    moving3.emplace_back(p[0], p[1], D == 3 ? p[D - 1] : 0.0);
  }
  for (const auto& p : c.fixed)
  {
    fixed3.points.emplace_back(p[0], p[1], D == 3 ? p[D - 1] : 0.0);
  }
  reg::IcpOptions options;
  options.method = reg::IcpMethod::PointToPoint;
  options.maximumIterations = 100;
  reg::IcpResult result;
  const double seconds = Seconds([&] { result = reg::RegisterIcp(moving3, fixed3, options); });
  Eigen::Matrix<double, D, D> rotation = result.transform.topLeftCorner<D, D>();
  Eigen::Matrix<double, D, 1> translation = result.transform.block<D, 1>(0, 3);
  Outcome<D> o = Evaluate<D>(c,
    [&](const def::PointsT<D>& points) {
      def::PointsT<D> out;
      for (const auto& p : points)
      {
        out.push_back(rotation * p + translation);
      }
      return out;
    },
    seconds);
  o.iterations = result.iterations;
  return o;
}

// ITK's anchor: the same grid, ITK's point-set metric and L-BFGS. ITK's
// v4 point-set metrics map their *fixed* points through the moving
// transform, so our moving vertices are ITK's fixed set.
Outcome<3> RunItk(const Case<3>& c, const def::FfdOptions& options, int iterations)
{
  using PointSet = itk::PointSet<double, 3>;
  using Metric = itk::EuclideanDistancePointSetToPointSetMetricv4<PointSet, PointSet, double>;
  using BSpline = itk::BSplineTransform<double, 3, 3>;
  def::BSplineGrid3 grid = def::MakeGrid<3>(c.moving, options.grid);
  BSpline::Pointer transform;
  const double seconds = Seconds([&] {
    auto itkFixed = PointSet::New();
    auto itkMoving = PointSet::New();
    for (size_t i = 0; i < c.moving.size(); ++i)
    {
      PointSet::PointType p;
      p[0] = c.moving[i].x();
      p[1] = c.moving[i].y();
      p[2] = c.moving[i].z();
      itkFixed->SetPoint(static_cast<PointSet::PointIdentifier>(i), p);
    }
    for (size_t i = 0; i < c.fixed.size(); ++i)
    {
      PointSet::PointType p;
      p[0] = c.fixed[i].x();
      p[1] = c.fixed[i].y();
      p[2] = c.fixed[i].z();
      itkMoving->SetPoint(static_cast<PointSet::PointIdentifier>(i), p);
    }
    transform = BSpline::New();
    BSpline::FixedParametersType fixedParameters(18);
    for (int a = 0; a < 3; ++a)
    {
      fixedParameters[a] = grid.size[static_cast<size_t>(a)];
      fixedParameters[3 + a] = grid.origin[a];
      fixedParameters[6 + a] = grid.spacing[a];
      for (int b = 0; b < 3; ++b)
      {
        fixedParameters[9 + 3 * a + b] = grid.direction(a, b);
      }
    }
    transform->SetFixedParameters(fixedParameters);
    BSpline::ParametersType zero(transform->GetNumberOfParameters());
    zero.Fill(0.0);
    transform->SetParametersByValue(zero);

    auto metric = Metric::New();
    metric->SetFixedPointSet(itkFixed);
    metric->SetMovingPointSet(itkMoving);
    metric->SetMovingTransform(transform);
    metric->Initialize();

    auto optimizer = itk::LBFGSOptimizerv4::New();
    optimizer->SetMetric(metric);
    optimizer->SetNumberOfIterations(static_cast<itk::SizeValueType>(iterations));
    optimizer->SetMaximumNumberOfFunctionEvaluations(static_cast<unsigned int>(2 * iterations));
    optimizer->SetGradientConvergenceTolerance(1e-7);
    optimizer->SetLineSearchAccuracy(0.9);
    optimizer->SetDefaultStepLength(1.0);
    optimizer->SetTrace(false);
    try
    {
      optimizer->StartOptimization();
    }
    catch (const itk::ExceptionObject& e)
    {
      std::fprintf(stderr, "ITK anchor: %s\n", e.GetDescription());
    }
  });
  // ITK's parameters have our layout (checked to 1e-9 mm in the unit test):
  // the same fold check applies to its result.
  const BSpline::ParametersType& parameters = transform->GetParameters();
  for (size_t i = 0; i < grid.coefficients.size(); ++i)
  {
    grid.coefficients[i] = parameters[static_cast<unsigned>(i)];
  }
  Eigen::Vector3d low = c.moving.front();
  Eigen::Vector3d high = low;
  for (const auto& p : c.moving)
  {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const double minimumJacobian = def::MinimumJacobianDeterminant<3>(grid, low, high, options.jacobianSamples);
  Outcome<3> o = Evaluate<3>(c,
    [&](const def::Points3& points) {
      def::Points3 out;
      for (const auto& p : points)
      {
        BSpline::InputPointType q;
        q[0] = p.x();
        q[1] = p.y();
        q[2] = p.z();
        const BSpline::OutputPointType r = transform->TransformPoint(q);
        out.emplace_back(r[0], r[1], r[2]);
      }
      return out;
    },
    seconds);
  o.minimumJacobian = minimumJacobian;
  return o;
}

double Median(std::vector<double> v)
{
  return v.empty() ? 0.0 : met::Median(v);
}

template <int D, typename F>
std::vector<double> Collect(const std::vector<Outcome<D>>& outcomes, F field)
{
  std::vector<double> v;
  for (const auto& o : outcomes)
  {
    v.push_back(field(o));
  }
  return v;
}

std::string PValue(const std::vector<double>& a, const std::vector<double>& b)
{
  try
  {
    const met::TestResult t = met::WilcoxonSignedRank(a, b, met::Alternative::Greater);
    char text[32];
    std::snprintf(text, sizeof text, "%.2g", t.PValue);
    return text;
  }
  catch (const std::exception&)
  {
    return "n/a";
  }
}

// Per level: FFD against ICP.
template <int D>
void PrintLevelTable(const std::string& title, const std::vector<Case<D>>& cases, const std::vector<Outcome<D>>& ffd,
  const std::vector<Outcome<D>>& icp)
{
  std::printf("\n%s\n", title.c_str());
  std::printf("level depth | -dRMSE FFD  ICP  FFD/ICP | p (Wilcoxon FFD>ICP) | vertex TRE mm: before  FFD   ICP"
              " | target TRE mm: before  FFD | min det J  folded | s/case FFD  ICP\n");
  std::vector<double> allReductionFfd;
  std::vector<double> allReductionIcp;
  for (int level = 0; level < 6; ++level)
  {
    std::vector<Outcome<D>> f;
    std::vector<Outcome<D>> r;
    for (size_t i = 0; i < cases.size(); ++i)
    {
      if (cases[i].level == level)
      {
        f.push_back(ffd[i]);
        r.push_back(icp[i]);
      }
    }
    if (f.empty())
    {
      continue;
    }
    const auto rf = Collect<D>(f, [](const Outcome<D>& o) { return o.reduction; });
    const auto ri = Collect<D>(r, [](const Outcome<D>& o) { return o.reduction; });
    allReductionFfd.insert(allReductionFfd.end(), rf.begin(), rf.end());
    allReductionIcp.insert(allReductionIcp.end(), ri.begin(), ri.end());
    const double mf = Median(rf);
    const double mi = Median(ri);
    std::vector<double> minimumJacobian = Collect<D>(f, [](const Outcome<D>& o) { return o.minimumJacobian; });
    const long folded = std::count_if(minimumJacobian.begin(), minimumJacobian.end(), [](double j) { return j <= 0.0; });
    char foldedText[48];
    std::snprintf(foldedText, sizeof foldedText, "%ld/%zu", folded, minimumJacobian.size());
    std::printf("L%d   %4.0f  |     %.3f  %.3f  %6.1f  | %-20s |         %6.3f  %5.3f  %5.3f |         %6.3f  %5.3f |"
                "  %6.3f  %6s |   %.3f  %.3f\n",
      level + 1, def::DeformationLevelAmplitudes[static_cast<size_t>(level)], mf, mi, mi > 0 ? mf / mi : 0.0,
      PValue(rf, ri).c_str(), Median(Collect<D>(f, [](const Outcome<D>& o) { return o.treBefore; })),
      Median(Collect<D>(f, [](const Outcome<D>& o) { return o.treAfter; })),
      Median(Collect<D>(r, [](const Outcome<D>& o) { return o.treAfter; })),
      Median(Collect<D>(f, [](const Outcome<D>& o) { return o.targetBefore; })),
      Median(Collect<D>(f, [](const Outcome<D>& o) { return o.targetAfter; })),
      *std::min_element(minimumJacobian.begin(), minimumJacobian.end()), foldedText,
      Median(Collect<D>(f, [](const Outcome<D>& o) { return o.seconds; })),
      Median(Collect<D>(r, [](const Outcome<D>& o) { return o.seconds; })));
  }
  if (!cases.empty() && !cases.front().covered.empty())
  {
    std::printf("partial view, mean true vertex TRE mm over the covered (seen) / uncovered vertices, and internal targets:\n");
    std::printf("level | covered: before  FFD    ICP  | uncovered: before  FFD    ICP  | targets: before  FFD    ICP\n");
    for (int level = 0; level < 6; ++level)
    {
      std::vector<Outcome<D>> f;
      std::vector<Outcome<D>> r;
      for (size_t i = 0; i < cases.size(); ++i)
      {
        if (cases[i].level == level)
        {
          f.push_back(ffd[i]);
          r.push_back(icp[i]);
        }
      }
      if (f.empty())
      {
        continue;
      }
      auto median = [](const std::vector<Outcome<D>>& v, double Outcome<D>::*field) {
        return Median(Collect<D>(v, [field](const Outcome<D>& o) { return o.*field; }));
      };
      std::printf("L%d    |          %5.3f  %5.3f  %5.3f |            %5.3f  %5.3f  %5.3f |          %5.3f  %5.3f  %5.3f\n",
        level + 1, median(f, &Outcome<D>::coveredBefore), median(f, &Outcome<D>::coveredAfter),
        median(r, &Outcome<D>::coveredAfter), median(f, &Outcome<D>::uncoveredBefore),
        median(f, &Outcome<D>::uncoveredAfter), median(r, &Outcome<D>::uncoveredAfter),
        median(f, &Outcome<D>::targetBefore), median(f, &Outcome<D>::targetAfter), median(r, &Outcome<D>::targetAfter));
    }
    double sums[6] = { 0, 0, 0, 0, 0, 0 };
    for (const auto& o : ffd)
    {
      sums[0] += o.coveredBefore;
      sums[1] += o.coveredAfter;
      sums[2] += o.uncoveredBefore;
      sums[3] += o.uncoveredAfter;
      sums[4] += o.targetBefore;
      sums[5] += o.targetAfter;
    }
    std::printf("all   | FFD changes the mean true TRE by %+.0f %% covered, %+.0f %% uncovered, %+.0f %% at internal targets\n",
      -100.0 * (1.0 - sums[1] / sums[0]), -100.0 * (1.0 - sums[3] / sums[2]), -100.0 * (1.0 - sums[5] / sums[4]));
  }
  const std::vector<double> treBefore = Collect<D>(ffd, [](const Outcome<D>& o) { return o.treBefore; });
  const std::vector<double> treAfter = Collect<D>(ffd, [](const Outcome<D>& o) { return o.treAfter; });
  double sumBefore = 0;
  double sumAfter = 0;
  for (size_t i = 0; i < treBefore.size(); ++i)
  {
    sumBefore += treBefore[i];
    sumAfter += treAfter[i];
  }
  const std::vector<double> times = Collect<D>(ffd, [](const Outcome<D>& o) { return o.seconds; });
  std::printf("all  L1-L6 | median -dRMSE FFD %.3f, ICP %.3f (x%.1f); Wilcoxon FFD>ICP p = %s; true vertex TRE reduced"
              " by %.0f %% (mean over cases); FFD time median %.3f s, max %.3f s\n",
    Median(allReductionFfd), Median(allReductionIcp),
    Median(allReductionIcp) > 0 ? Median(allReductionFfd) / Median(allReductionIcp) : 0.0,
    PValue(allReductionFfd, allReductionIcp).c_str(), 100.0 * (1.0 - sumAfter / sumBefore), Median(times),
    *std::max_element(times.begin(), times.end()));
}

struct Kidney
{
  reg::Surface surface;
  reg::Points normals; ///< outward
  Eigen::Vector3d centroid;
  std::vector<int> locations;
  def::Points3 targets; ///< internal, rest
};

Kidney LoadKidney(const std::string& path)
{
  Kidney k;
  k.surface = regtest::LoadSurface(path);
  k.normals = reg::ComputeOutwardVertexNormals(k.surface.points, k.surface.triangles, &k.centroid);
  k.locations = def::SpreadLocations<3>(k.surface.points, Locations);
  // Internal targets: 60 % of the way from the centroid to each location.
  for (int l : k.locations)
  {
    k.targets.push_back(k.centroid + 0.6 * (k.surface.points[static_cast<size_t>(l)] - k.centroid));
  }
  return k;
}

// Keeps the part of the deformed surface a laparoscope above `location` sees
// and adds Gaussian noise.
def::Points3 PartialNoisy(const Kidney& k, const def::Points3& deformed, int location, double noise, unsigned seed,
  std::vector<char>& covered)
{
  reg::Surface s;
  s.points = deformed;
  s.triangles = k.surface.triangles;
  const Eigen::Vector3d eye = k.centroid + 3.0 * (k.surface.points[static_cast<size_t>(location)] - k.centroid);
  reg::Surface visible = reg::VisiblePart(s, eye);
  std::mt19937_64 random(seed);
  std::normal_distribution<double> gauss(0.0, noise);
  // The visible points are copies of deformed vertices: mark those as covered.
  reg::PointLocator locator(deformed);
  covered.assign(deformed.size(), 0);
  def::Points3 out;
  for (const auto& p : visible.points)
  {
    const reg::ClosestPoint c = locator.Nearest(p);
    if (c.squaredDistance < 1e-12)
    {
      covered[static_cast<size_t>(c.index)] = 1;
    }
    out.push_back(p + Eigen::Vector3d(gauss(random), gauss(random), gauss(random)));
  }
  return out;
}

std::vector<Case<3>> MakeCases3(const Kidney& k, bool partial, int minimumLevel)
{
  std::vector<Case<3>> cases;
  for (int l = 0; l < Locations; ++l)
  {
    for (int level = minimumLevel - 1; level < 6; ++level)
    {
      const int vertex = k.locations[static_cast<size_t>(l)];
      const auto deformation = def::ToolDeformation<3>(k.surface.points, vertex, k.normals[static_cast<size_t>(vertex)],
        def::DeformationLevelAmplitudes[static_cast<size_t>(level)], l % 2 == 1, Sigma);
      Case<3> c;
      c.location = l;
      c.level = level;
      c.moving = k.surface.points;
      c.trueVertices = deformation.Apply(c.moving);
      if (partial)
      {
        c.fixed = PartialNoisy(k, c.trueVertices, vertex, 0.3, static_cast<unsigned>(100 * l + level), c.covered);
      }
      else
      {
        c.fixed = c.trueVertices;
      }
      c.targets = k.targets;
      c.targets.push_back(k.surface.points[static_cast<size_t>(vertex)] - 5.0 * k.normals[static_cast<size_t>(vertex)]);
      c.trueTargets = deformation.Apply(c.targets);
      cases.push_back(std::move(c));
    }
  }
  return cases;
}

std::vector<Case<2>> MakeCases2(const Kidney& k, int minimumLevel)
{
  // The outline projected on the kidney's two longest principal axes.
  const regtest::Frame frame = regtest::PrincipalFrame(k.surface.points);
  const Eigen::Vector3d u = frame.axes.col(0).normalized();
  const Eigen::Vector3d v = (frame.axes.col(1) - frame.axes.col(1).dot(u) * u).normalized();
  const def::Points2 outline = def::ProjectedBoundary(k.surface.points, k.surface.triangles, u, v, 0.5);
  const def::Points2 normals = def::OutlineNormals(outline);
  const std::vector<int> locations = def::SpreadLocations<2>(outline, Locations);
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const auto& p : outline)
  {
    centroid += p / static_cast<double>(outline.size());
  }
  std::vector<Case<2>> cases;
  for (int l = 0; l < Locations; ++l)
  {
    for (int level = minimumLevel - 1; level < 6; ++level)
    {
      const int vertex = locations[static_cast<size_t>(l)];
      const auto deformation = def::ToolDeformation<2>(outline, vertex, normals[static_cast<size_t>(vertex)],
        def::DeformationLevelAmplitudes[static_cast<size_t>(level)], l % 2 == 1, Sigma);
      Case<2> c;
      c.location = l;
      c.level = level;
      c.moving = outline;
      c.trueVertices = deformation.Apply(outline);
      c.fixed = c.trueVertices;
      for (int t : locations)
      {
        c.targets.push_back(centroid + 0.6 * (outline[static_cast<size_t>(t)] - centroid));
      }
      c.trueTargets = deformation.Apply(c.targets);
      cases.push_back(std::move(c));
    }
  }
  return cases;
}

template <int D>
void RunTable(const std::string& title, const std::vector<Case<D>>& cases, const def::FfdOptions& options)
{
  std::vector<Outcome<D>> ffd;
  std::vector<Outcome<D>> icp;
  for (const auto& c : cases)
  {
    ffd.push_back(RunFfd<D>(c, options));
    icp.push_back(RunIcp<D>(c));
  }
  PrintLevelTable<D>(title, cases, ffd, icp);
}

void PrintSweepRow(const std::string& label, const std::vector<Outcome<3>>& outcomes, const std::string& extra = "")
{
  const long folded = std::count_if(outcomes.begin(), outcomes.end(), [](const Outcome<3>& o) { return o.minimumJacobian <= 0.0; });
  std::printf("  %-22s | -dRMSE %.3f | vertex TRE %.3f mm | target TRE %.3f mm | min det J %6.3f, folded %ld/%zu | %.3f s/case%s\n",
    label.c_str(), Median(Collect<3>(outcomes, [](const Outcome<3>& o) { return o.reduction; })),
    Median(Collect<3>(outcomes, [](const Outcome<3>& o) { return o.treAfter; })),
    Median(Collect<3>(outcomes, [](const Outcome<3>& o) { return o.targetAfter; })),
    [&] {
      auto v = Collect<3>(outcomes, [](const Outcome<3>& o) { return o.minimumJacobian; });
      return *std::min_element(v.begin(), v.end());
    }(),
    folded, outcomes.size(), Median(Collect<3>(outcomes, [](const Outcome<3>& o) { return o.seconds; })), extra.c_str());
}

// Before / after picture of one case: the model coloured by its closest-point
// distance to the fixed cloud (mm), before FFD on the left, after on the right.
void WritePicture(const Kidney& k, const Case<3>& c, const def::FfdOptions& options, const std::string& path)
{
  std::string why;
  if (!lapnav::pictures::OffScreenRenderingAvailable(&why))
  {
    std::printf("picture skipped: %s\n", why.c_str());
    return;
  }
  const def::FfdResult result = def::RegisterFfd(c.moving, c.fixed, options);
  const def::Points3 after = def::TransformPoints<3>(result.grid, c.moving);
  reg::PointLocator locator(c.fixed);
  auto makeMesh = [&](const def::Points3& points) {
    auto mesh = vtkSmartPointer<vtkPolyData>::New();
    vtkNew<vtkPoints> vtkpoints;
    vtkNew<vtkDoubleArray> distance;
    distance->SetName("distance");
    for (const auto& p : points)
    {
      vtkpoints->InsertNextPoint(p.data());
      distance->InsertNextValue(std::sqrt(locator.Nearest(p).squaredDistance));
    }
    vtkNew<vtkCellArray> polys;
    for (const auto& t : k.surface.triangles)
    {
      const vtkIdType ids[3] = { t[0], t[1], t[2] };
      polys->InsertNextCell(3, ids);
    }
    mesh->SetPoints(vtkpoints);
    mesh->SetPolys(polys);
    mesh->GetPointData()->SetScalars(distance);
    return mesh;
  };
  const double maximum = def::DeformationLevelAmplitudes[static_cast<size_t>(c.level)] * 0.5;
  vtkNew<vtkLookupTable> lut;
  lut->SetHueRange(0.66, 0.0);
  lut->SetTableRange(0.0, maximum);
  lut->Build();
  auto window = lapnav::pictures::NewOffScreenWindow(1200, 600);
  vtkRenderer* left = lapnav::pictures::FirstRenderer(window);
  left->SetViewport(0.0, 0.0, 0.5, 1.0);
  vtkNew<vtkRenderer> right;
  right->SetViewport(0.5, 0.0, 1.0, 1.0);
  right->SetBackground(1, 1, 1);
  window->AddRenderer(right);
  const char* titles[2] = { "before FFD", "after FFD" };
  vtkRenderer* renderers[2] = { left, right };
  char text[2][160];
  std::snprintf(text[0], sizeof text[0], "%s: RMSE %.2f mm", titles[0], result.rmseBefore);
  std::snprintf(text[1], sizeof text[1], "%s: RMSE %.3f mm, -dRMSE %.3f, min det J %.2f", titles[1], result.rmseAfter,
    result.relativeRmseReduction, result.minimumJacobianDeterminant);
  for (int side = 0; side < 2; ++side)
  {
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(makeMesh(side == 0 ? c.moving : after));
    mapper->SetLookupTable(lut);
    mapper->SetScalarRange(0.0, maximum);
    mapper->SetScalarModeToUsePointData();
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    renderers[side]->AddActor(actor);
    vtkNew<vtkTextActor> label;
    label->SetInput(text[side]);
    label->GetTextProperty()->SetColor(0, 0, 0);
    label->GetTextProperty()->SetFontSize(18);
    label->SetDisplayPosition(side == 0 ? 10 : 610, 570);
    renderers[side]->AddActor2D(label);
    renderers[side]->ResetCamera();
    vtkCamera* camera = renderers[side]->GetActiveCamera();
    const Eigen::Vector3d centre = k.surface.points[static_cast<size_t>(k.locations[static_cast<size_t>(c.location)])];
    const Eigen::Vector3d n = k.normals[static_cast<size_t>(k.locations[static_cast<size_t>(c.location)])];
    const Eigen::Vector3d eye = k.centroid + 250.0 * (n + (centre - k.centroid).normalized()).normalized();
    camera->SetFocalPoint(k.centroid.data());
    camera->SetPosition(eye.data());
    renderers[side]->ResetCamera();
    camera->Zoom(0.9);
  }
  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(lut);
  bar->SetTitle("mm to cloud");
  bar->SetNumberOfLabels(4);
  bar->GetTitleTextProperty()->SetColor(0, 0, 0);
  bar->GetLabelTextProperty()->SetColor(0, 0, 0);
  bar->SetPosition(0.85, 0.1);
  bar->SetWidth(0.12);
  bar->SetHeight(0.8);
  right->AddActor2D(bar);
  lapnav::pictures::WritePng(window, path);
  std::printf("picture: %s (location %d, L%d)\n", path.c_str(), c.location, c.level + 1);
}
} // namespace

int main(int argc, char** argv)
{
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  bool quick = false;
  int itkCases = 6;
  std::string picture;
  std::string only; // "", "3d", "2d", "partial", "sweeps" or "anchor"
  def::FfdOptions defaults;
  int minimumLevel = 1; // cases from this level on (1..6)
  std::vector<int> itkIterationCounts = { 100, 400 };
  auto run = [&](const char* part) { return only.empty() || only == part; };
  for (int i = 1; i < argc; ++i)
  {
    if (std::strcmp(argv[i], "--quick") == 0)
    {
      quick = true;
    }
    else if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc)
    {
      only = argv[++i];
    }
    else if (std::strcmp(argv[i], "--picture") == 0 && i + 1 < argc)
    {
      picture = argv[++i];
    }
    else if (std::strcmp(argv[i], "--itk-cases") == 0 && i + 1 < argc)
    {
      itkCases = std::atoi(argv[++i]);
    }
    else if (std::strcmp(argv[i], "--min-level") == 0 && i + 1 < argc)
    {
      minimumLevel = std::atoi(argv[++i]);
    }
    else if (std::strcmp(argv[i], "--bending") == 0 && i + 1 < argc)
    {
      defaults.bendingWeight = std::atof(argv[++i]);
    }
    else if (std::strcmp(argv[i], "--displacement") == 0 && i + 1 < argc)
    {
      defaults.displacementWeight = std::atof(argv[++i]);
    }
    else if (std::strcmp(argv[i], "--itk-iterations") == 0 && i + 1 < argc)
    {
      itkIterationCounts = { std::atoi(argv[++i]) };
    }
    else if (std::strcmp(argv[i], "--membrane") == 0 && i + 1 < argc)
    {
      defaults.membraneWeight = std::atof(argv[++i]);
    }
    else if (std::strcmp(argv[i], "--floor") == 0 && i + 1 < argc)
    {
      const std::string v = argv[++i];
      if (v == "none")
      {
        defaults.jacobianFloor.reset();
      }
      else
      {
        defaults.jacobianFloor = std::atof(v.c_str());
      }
    }
    else
    {
      std::fprintf(stderr, "usage: bench_deformation [--quick] [--itk-cases N] [--picture out.png]"
                           " [--only 3d|2d|partial|sweeps|anchor] [--min-level 1..6] [--bending W] [--membrane W] [--displacement W] [--floor F|none] [--itk-iterations N]\n");
      return 2;
    }
  }
  const std::string kidneyPath = regtest::SharedDataPath("sksvtk_kidney/kidney.vtk");
  if (kidneyPath.empty())
  {
    std::printf("bench_deformation: ../shared/data/sksvtk_kidney/kidney.vtk is missing: skipped\n");
    return 0;
  }
  const Kidney kidney = LoadKidney(kidneyPath);
  Eigen::Vector3d low = kidney.surface.points.front();
  Eigen::Vector3d high = low;
  for (const auto& p : kidney.surface.points)
  {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const def::BSplineGrid3 grid = def::MakeGrid<3>(kidney.surface.points, defaults.grid);
  std::printf("bench_deformation: kidney %zu vertices, %zu triangles, extent %.1f x %.1f x %.1f mm; %u hardware threads;"
              " FFD: spacing extent/%.0f (grid %d x %d x %d), bending %.3g, membrane %.3g, displacement %.3g (-1: by cost), det J floor %s, <= %d iterations,"
              " tolerance %.0e\n",
    kidney.surface.points.size(), kidney.surface.triangles.size(), high.x() - low.x(), high.y() - low.y(),
    high.z() - low.z(), std::thread::hardware_concurrency(), defaults.grid.gridFraction, grid.size[0], grid.size[1],
    grid.size[2], defaults.bendingWeight, defaults.membraneWeight,
    defaults.displacementWeight ? *defaults.displacementWeight : -1.0,
    defaults.jacobianFloor ? std::to_string(*defaults.jacobianFloor).c_str() : "none", defaults.maximumIterations,
    defaults.relativeCostTolerance);
  std::printf("cases: %d locations x 6 levels (L1-L6 depth 2..12 mm, Gaussian sigma %.0f mm; even locations indent, odd"
              " push); ICP = rigid point-to-point, 100 iterations\n",
    Locations, Sigma);

  std::vector<Case<3>> full = MakeCases3(kidney, false, minimumLevel);
  if (!picture.empty())
  {
    for (const auto& c : full)
    {
      if (c.location == 3 && c.level == 3)
      {
        WritePicture(kidney, c, defaults, picture);
      }
    }
    return 0;
  }
  if (quick)
  {
    full.resize(12);
  }
  if (run("3d"))
  {
    RunTable<3>("3-D, full kidney surface (fixed = deformed vertices)", full, defaults);
  }
  if (!quick && run("2d"))
  {
    std::vector<Case<2>> outline = MakeCases2(kidney, minimumLevel);
    std::printf("\n2-D outline: %zu points (silhouette on the two longest principal axes, 0.5 mm pixels)\n",
      outline.front().moving.size());
    RunTable<2>("2-D, projected outline", outline, defaults);
  }
  if (!quick && run("partial"))
  {
    def::FfdOptions partialOptions = defaults;
    partialOptions.correspondence = def::Correspondence::FixedToMoving;
    std::vector<Case<3>> partial = MakeCases3(kidney, true, minimumLevel);
    RunTable<3>("3-D, visible part only (laparoscope above the location), 0.3 mm noise, fixed-to-moving cost", partial,
      partialOptions);
  }

  // E1 and E2 on L4 (8 mm, the peer's case).
  std::vector<Case<3>> l4;
  for (const auto& c : full)
  {
    if (c.level == 3)
    {
      l4.push_back(c);
    }
  }
  if (run("sweeps"))
  {
  std::printf("\nE1: grid spacing on L4 (8 mm), %zu cases\n", l4.size());
  std::vector<std::pair<std::string, def::GridOptions>> grids;
  for (double f : { 5.0, 10.0, 15.0, 20.0 })
  {
    def::GridOptions g;
    g.gridFraction = f;
    grids.emplace_back("extent/" + std::to_string(static_cast<int>(f)), g);
  }
  for (int n : { 5, 6, 10 })
  {
    def::GridOptions g;
    g.controlPoints = n;
    grids.emplace_back(std::to_string(n) + " control points", g);
  }
  for (const auto& g : grids)
  {
    def::FfdOptions o = defaults;
    o.grid = g.second;
    std::vector<Outcome<3>> outcomes;
    for (const auto& c : l4)
    {
      outcomes.push_back(RunFfd<3>(c, o));
    }
    PrintSweepRow(g.first, outcomes);
  }
  // E3: what each fold-prevention option costs, on the level that folded
  // most with the old defaults (L6), full surface and partial view.
  {
    def::FfdOptions old;
    old.bendingWeight = 0.1;
    old.membraneWeight = 0.0;
    old.displacementWeight = 0.0;
    old.jacobianFloor.reset();
    std::vector<std::pair<std::string, def::FfdOptions>> variants;
    variants.emplace_back("old: bending 0.1 only", old);
    def::FfdOptions o = old;
    o.bendingWeight = 1.0;
    variants.emplace_back("bending 1", o);
    o = old;
    o.membraneWeight = 0.1;
    variants.emplace_back("+ membrane 0.1", o);
    o = old;
    o.displacementWeight = 0.1;
    variants.emplace_back("+ displacement 0.1", o);
    o = old;
    o.jacobianFloor = 0.2;
    variants.emplace_back("+ det J floor 0.2", o);
    o = defaults;
    o.jacobianFloor.reset();
    variants.emplace_back("defaults, no floor", o);
    variants.emplace_back("defaults", defaults);
    std::vector<Case<3>> hard;
    for (const auto& c : full)
    {
      if (c.level == 5)
      {
        hard.push_back(c);
      }
    }
    std::printf("\nE3: fold prevention on L6 (12 mm), %zu cases, full surface (defaults: bending %.3g, membrane"
                " %.3g, displacement by cost, floor %s)\n",
      hard.size(), defaults.bendingWeight, defaults.membraneWeight,
      defaults.jacobianFloor ? std::to_string(*defaults.jacobianFloor).c_str() : "none");
    for (const auto& v : variants)
    {
      std::vector<Outcome<3>> outcomes;
      for (const auto& c : hard)
      {
        outcomes.push_back(RunFfd<3>(c, v.second));
      }
      PrintSweepRow(v.first, outcomes);
    }
    std::vector<Case<3>> partialHard;
    for (const auto& c : MakeCases3(kidney, true, 6))
    {
      partialHard.push_back(c);
    }
    std::printf("E3: the same, visible part only (fixed-to-moving cost), %zu cases\n", partialHard.size());
    for (const auto& v : variants)
    {
      def::FfdOptions po = v.second;
      po.correspondence = def::Correspondence::FixedToMoving;
      std::vector<Outcome<3>> outcomes;
      for (const auto& c : partialHard)
      {
        outcomes.push_back(RunFfd<3>(c, po));
      }
      char extra[96];
      std::snprintf(extra, sizeof extra, " | uncovered TRE %.3f mm",
        Median(Collect<3>(outcomes, [](const Outcome<3>& x) { return x.uncoveredAfter; })));
      PrintSweepRow(v.first, outcomes, extra);
    }
    if (!defaults.displacementWeight)
    {
      def::FfdOptions po = defaults;
      po.correspondence = def::Correspondence::FixedToMoving;
      po.displacementWeight = 0.01;
      std::vector<Outcome<3>> outcomes;
      for (const auto& c : partialHard)
      {
        outcomes.push_back(RunFfd<3>(c, po));
      }
      char extra[96];
      std::snprintf(extra, sizeof extra, " | uncovered TRE %.3f mm",
        Median(Collect<3>(outcomes, [](const Outcome<3>& x) { return x.uncoveredAfter; })));
      PrintSweepRow("defaults, displ. 0.01", outcomes, extra);
    }
  }

  std::printf("\nE2: iterations on L4 (8 mm), cost tolerance 0 (every iteration runs)\n");
  for (int iterations : { 1, 10, 100, 1000 })
  {
    def::FfdOptions o = defaults;
    o.maximumIterations = iterations;
    o.relativeCostTolerance = 0.0;
    std::vector<Outcome<3>> outcomes;
    for (const auto& c : l4)
    {
      outcomes.push_back(RunFfd<3>(c, o));
    }
    PrintSweepRow(std::to_string(iterations) + " iterations", outcomes);
  }

  }
  // The ITK anchor on a subset: same cases, same grid.
  const int anchorCount = run("anchor") ? std::min<int>(itkCases, static_cast<int>(full.size())) : 0;
  if (anchorCount > 0)
  {
    std::printf("\nAnchor: ITK 5.2 BSplineTransform + EuclideanDistancePointSetToPointSetMetricv4 + LBFGSOptimizerv4,"
                " same grid, %d cases (locations 0-%d, L1-L6)\n",
      anchorCount, (anchorCount - 1) / 6);
    for (int itkIterations : itkIterationCounts)
    {
      std::vector<Outcome<3>> ours;
      std::vector<Outcome<3>> theirs;
      for (int i = 0; i < anchorCount; ++i)
      {
        ours.push_back(RunFfd<3>(full[static_cast<size_t>(i)], defaults));
        theirs.push_back(RunItk(full[static_cast<size_t>(i)], defaults, itkIterations));
      }
      const double tOurs = Median(Collect<3>(ours, [](const Outcome<3>& o) { return o.seconds; }));
      const double tItk = Median(Collect<3>(theirs, [](const Outcome<3>& o) { return o.seconds; }));
      const double rOurs = Median(Collect<3>(ours, [](const Outcome<3>& o) { return o.reduction; }));
      const double rItk = Median(Collect<3>(theirs, [](const Outcome<3>& o) { return o.reduction; }));
      PrintSweepRow("LapNav FFD", ours);
      PrintSweepRow("ITK L-BFGS " + std::to_string(itkIterations) + " it", theirs);
      std::printf("  ratio: LapNav is %.1fx faster than ITK, -dRMSE ratio LapNav/ITK %.2f\n", tItk / tOurs,
        rItk > 0 ? rOurs / rItk : 0.0);
    }
  }
  return 0;
}
