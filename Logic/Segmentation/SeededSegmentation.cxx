#include "SeededSegmentation.h"
#include "SeededSegmentationInternal.h"

#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkPointData.h>

#include <Eigen/LU>
#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <deque>
#include <sstream>
#include <stdexcept>

namespace lapnav::segmentation
{
using namespace internal;

namespace
{
std::string Format(const Eigen::Vector3d& p)
{
  std::ostringstream s;
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

void Report(const SeededSegmentationOptions& options, double fraction, const std::string& stage)
{
  if (options.Progress)
    options.Progress(fraction, stage);
}

void RequireFiniteValue(double value, const std::string& name, bool positive)
{
  if (!std::isfinite(value) || (positive && !(value > 0.0)))
  {
    throw std::invalid_argument("SegmentFromSeeds: " + name + " must be a " + (positive ? "positive " : "") +
      "finite number, not " + std::to_string(value));
  }
}

// Separable Gaussian along one axis of the ROI block, edges clamped.
void SmoothAxis(std::vector<float>& values, const std::array<int, 3>& size, int axis, double sigmaVoxels)
{
  if (!(sigmaVoxels > 0.05))
    return;
  const int radius = static_cast<int>(std::ceil(3.0 * sigmaVoxels));
  std::vector<double> kernel(2 * radius + 1);
  double sum = 0.0;
  for (int r = -radius; r <= radius; ++r)
    sum += kernel[r + radius] = std::exp(-0.5 * r * r / (sigmaVoxels * sigmaVoxels));
  for (double& k : kernel)
    k /= sum;
  const long long stride = axis == 0 ? 1 : axis == 1 ? size[0] : static_cast<long long>(size[0]) * size[1];
  const int n = size[axis];
  std::vector<float> line(n);
  const long long total = static_cast<long long>(size[0]) * size[1] * size[2];
  for (long long start = 0; start < total; ++start)
  {
    // Visit each line once, from its first voxel along `axis`.
    const long long position = (start / stride) % n;
    if (position != 0)
      continue;
    for (int t = 0; t < n; ++t)
      line[t] = values[start + t * stride];
    for (int t = 0; t < n; ++t)
    {
      double acc = 0.0;
      for (int r = -radius; r <= radius; ++r)
        acc += kernel[r + radius] * line[std::clamp(t + r, 0, n - 1)];
      values[start + t * stride] = static_cast<float>(acc);
    }
  }
}

std::vector<bool> SolveRandomWalker(const RoiProblem& p, const SeededSegmentationOptions& options, int& iterations,
  double& residual)
{
  const long long n = p.Count();
  std::vector<int> unknownIndex(n, -1);
  int unknowns = 0;
  for (long long v = 0; v < n; ++v)
    if (p.Seeds[v] == Unknown)
      unknownIndex[v] = unknowns++;
  std::vector<bool> inside(n, false);
  for (long long v = 0; v < n; ++v)
    inside[v] = p.Seeds[v] == Foreground;
  iterations = 0;
  residual = 0.0;
  if (unknowns == 0)
    return inside;

  // Diffusion on an anisotropic grid: the conductance of a link scales with 1/h^2.
  const double hMin = std::min({ p.Spacing[0], p.Spacing[1], p.Spacing[2] });
  double axisFactor[3];
  for (int a = 0; a < 3; ++a)
    axisFactor[a] = (hMin / p.Spacing[a]) * (hMin / p.Spacing[a]);
  const double scale = options.EdgeScaleHu;

  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(static_cast<size_t>(unknowns) * 7);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(unknowns);
  std::vector<double> diagonal(unknowns, 0.0);
  for (int k = 0; k < p.Size[2]; ++k)
  {
    for (int j = 0; j < p.Size[1]; ++j)
    {
      for (int i = 0; i < p.Size[0]; ++i)
      {
        const long long v = p.Index(i, j, k);
        const int row = unknownIndex[v];
        if (row < 0)
          continue;
        const int offsets[6][3] = { { -1, 0, 0 }, { 1, 0, 0 }, { 0, -1, 0 }, { 0, 1, 0 }, { 0, 0, -1 }, { 0, 0, 1 } };
        for (int e = 0; e < 6; ++e)
        {
          const int ni = i + offsets[e][0], nj = j + offsets[e][1], nk = k + offsets[e][2];
          if (ni < 0 || nj < 0 || nk < 0 || ni >= p.Size[0] || nj >= p.Size[1] || nk >= p.Size[2])
            continue;
          const long long u = p.Index(ni, nj, nk);
          const double d = (p.Smoothed[v] - p.Smoothed[u]) / scale;
          const double w = (std::exp(-d * d) + 1e-6) * axisFactor[e / 2];
          diagonal[row] += w;
          if (unknownIndex[u] >= 0)
            triplets.emplace_back(row, unknownIndex[u], -w);
          else if (p.Seeds[u] == Foreground)
            b[row] += w;
        }
      }
    }
  }
  if (options.PriorWeight > 0.0)
  {
    // The foreground's HU model from the seed regions.
    double sum = 0.0, sumSquares = 0.0;
    long long count = 0;
    for (long long v = 0; v < n; ++v)
      if (p.Seeds[v] == Foreground)
      {
        sum += p.Smoothed[v];
        sumSquares += static_cast<double>(p.Smoothed[v]) * p.Smoothed[v];
        ++count;
      }
    const double mean = sum / std::max<long long>(count, 1);
    const double sd = std::max(3.0, std::sqrt(std::max(0.0, sumSquares / std::max<long long>(count, 1) - mean * mean)));
    for (long long v = 0; v < n; ++v)
    {
      const int row = unknownIndex[v];
      if (row < 0)
        continue;
      const double z = (p.Smoothed[v] - mean) / sd;
      const double likelihood = std::exp(-0.5 * z * z);
      // a (x - 1)^2 + b x^2 with a + b = 1 adds 1 to the diagonal and a to the right side.
      diagonal[row] += options.PriorWeight;
      b[row] += options.PriorWeight * likelihood;
    }
  }
  for (int r = 0; r < unknowns; ++r)
    triplets.emplace_back(r, r, diagonal[r]);
  Eigen::SparseMatrix<double> laplacian(unknowns, unknowns);
  laplacian.setFromTriplets(triplets.begin(), triplets.end());

  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper,
    Eigen::DiagonalPreconditioner<double>>
    solver;
  solver.setTolerance(options.SolverTolerance);
  solver.setMaxIterations(options.SolverMaximumIterations);
  solver.compute(laplacian);
  const Eigen::VectorXd x = solver.solve(b);
  iterations = static_cast<int>(solver.iterations());
  residual = solver.error();
  for (long long v = 0; v < n; ++v)
    if (unknownIndex[v] >= 0)
      inside[v] = x[unknownIndex[v]] >= 0.5;
  return inside;
}
} // namespace

const char* SegmentationMethodName(SegmentationMethod method)
{
  return method == SegmentationMethod::RandomWalker ? "random-walker" : "level-set";
}

SegmentationMethod SegmentationMethodFromName(const std::string& name)
{
  if (name == "random-walker")
    return SegmentationMethod::RandomWalker;
  if (name == "level-set")
    return SegmentationMethod::FastMarchingLevelSet;
  throw std::invalid_argument("unknown segmentation method '" + name + "' (expected random-walker or level-set)");
}

SeededSegmentationOptions SegmentationPreset(const std::string& organ, bool contrast)
{
  SeededSegmentationOptions o;
  if (organ == "kidney")
  {
    if (contrast)
    {
      // Portal-venous kidney enhances to 150-250 HU, well above its neighbours.
      o.HuMinimum = 60.0;
      o.BackgroundAboveHu = 450.0;
      o.EdgeScaleHu = 30.0;
    }
    return o;
  }
  if (organ == "liver")
  {
    o.DefaultRoiMargin = 80.0;
    o.SeedRadius = 20.0;
    if (contrast)
    {
      o.HuMinimum = 40.0;
      o.EdgeScaleHu = 25.0;
    }
    return o;
  }
  throw std::invalid_argument("no segmentation preset for organ '" + organ + "' (expected kidney or liver)");
}

Eigen::Vector3d RasToIjk(const Eigen::Matrix4d& ijkToRas, const Eigen::Vector3d& ras)
{
  return ijkToRas.topLeftCorner<3, 3>().inverse() * (ras - ijkToRas.topRightCorner<3, 1>());
}

Eigen::Vector3d IjkToRas(const Eigen::Matrix4d& ijkToRas, const Eigen::Vector3d& ijk)
{
  return ijkToRas.topLeftCorner<3, 3>() * ijk + ijkToRas.topRightCorner<3, 1>();
}

double VoxelVolume(const Eigen::Matrix4d& ijkToRas)
{
  return std::abs(ijkToRas.topLeftCorner<3, 3>().determinant());
}

void RequireVolumeImage(vtkImageData* image, const Eigen::Matrix4d& ijkToRas, const std::string& what)
{
  if (!image || !image->GetPointData() || !image->GetPointData()->GetScalars())
    throw std::invalid_argument(what + ": no image data");
  int dims[3];
  image->GetDimensions(dims);
  if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
  {
    throw std::invalid_argument(what + ": the image is not 3D (" + std::to_string(dims[0]) + " x " +
      std::to_string(dims[1]) + " x " + std::to_string(dims[2]) + " voxels)");
  }
  if (image->GetNumberOfScalarComponents() != 1)
  {
    throw std::invalid_argument(what + ": the image has " + std::to_string(image->GetNumberOfScalarComponents()) +
      " components per voxel (a 4D or colour image?); a CT has one");
  }
  if (!ijkToRas.allFinite() || !(std::abs(ijkToRas.topLeftCorner<3, 3>().determinant()) > 1e-12))
    throw std::invalid_argument(what + ": the IJK-to-RAS matrix is singular or not finite");
}

SeededSegmentationResult SegmentFromSeeds(vtkImageData* ct, const Eigen::Matrix4d& ijkToRas,
  const SeededSegmentationOptions& options)
{
  RequireVolumeImage(ct, ijkToRas, "SegmentFromSeeds");
  if (options.ForegroundSeeds.empty())
    throw std::invalid_argument("SegmentFromSeeds: at least one foreground seed is needed");
  RequireFiniteValue(options.SeedRadius, "SeedRadius", true);
  RequireFiniteValue(options.SeedToleranceHu, "SeedToleranceHu", true);
  RequireFiniteValue(options.SmoothingSigma + 1.0, "SmoothingSigma", false);
  RequireFiniteValue(options.EdgeScaleHu, "EdgeScaleHu", true);
  RequireFiniteValue(options.LevelSetEdgeScaleHu, "LevelSetEdgeScaleHu", true);
  RequireFiniteValue(options.InitialFrontTime, "InitialFrontTime", true);
  if (options.LevelSetIterations < 0 || options.LevelSetIterations > 100000)
    throw std::invalid_argument("SegmentFromSeeds: LevelSetIterations must be 0..100000, not " + std::to_string(options.LevelSetIterations));
  if (options.SolverMaximumIterations < 1 || !(options.SolverTolerance > 0.0))
    throw std::invalid_argument("SegmentFromSeeds: the CG solver needs at least one iteration and a positive tolerance");
  RequireFiniteValue(options.PriorWeight + 1.0, "PriorWeight", true);
  RequireFiniteValue(options.DefaultRoiMargin, "DefaultRoiMargin", true);
  if (options.SmoothingSigma < 0.0)
    throw std::invalid_argument("SegmentFromSeeds: SmoothingSigma must be >= 0, not " + std::to_string(options.SmoothingSigma));
  if (std::isnan(options.HuMinimum) || std::isnan(options.HuMaximum) || !(options.HuMinimum < options.HuMaximum))
  {
    throw std::invalid_argument("SegmentFromSeeds: the HU window [" + std::to_string(options.HuMinimum) + ", " +
      std::to_string(options.HuMaximum) + "] is empty");
  }

  int dims[3];
  ct->GetDimensions(dims);
  vtkDataArray* scalars = ct->GetPointData()->GetScalars();
  auto rawValue = [&](int i, int j, int k) {
    return scalars->GetComponent((static_cast<vtkIdType>(k) * dims[1] + j) * dims[0] + i, 0);
  };

  auto checkSeed = [&](const Eigen::Vector3d& ras, const char* kind) {
    if (!ras.allFinite())
      throw std::invalid_argument(std::string("SegmentFromSeeds: ") + kind + " seed " + Format(ras) + " is not finite");
    const Eigen::Vector3d ijk = RasToIjk(ijkToRas, ras);
    for (int a = 0; a < 3; ++a)
    {
      if (ijk[a] < -0.5 || ijk[a] > dims[a] - 0.5)
      {
        throw std::invalid_argument(std::string("SegmentFromSeeds: ") + kind + " seed " + Format(ras) +
          " mm is outside the volume (voxel " + Format(ijk) + ")");
      }
    }
    return Eigen::Vector3i(static_cast<int>(std::lround(ijk[0])), static_cast<int>(std::lround(ijk[1])),
      static_cast<int>(std::lround(ijk[2])));
  };
  std::vector<Eigen::Vector3i> foreground, background;
  for (const auto& s : options.ForegroundSeeds)
  {
    const Eigen::Vector3i v = checkSeed(s, "foreground");
    const double hu = rawValue(v[0], v[1], v[2]);
    if (hu < options.AirHu)
    {
      throw std::invalid_argument("SegmentFromSeeds: foreground seed " + Format(s) + " mm is in air (" +
        std::to_string(static_cast<int>(std::lround(hu))) + " HU)");
    }
    foreground.push_back(v);
  }
  for (const auto& s : options.BackgroundSeeds)
    background.push_back(checkSeed(s, "background"));

  // The ROI as an IJK box of voxel centres inside the RAS box.
  RasBox box = options.Roi;
  if (options.HasRoi)
  {
    if (!box.Minimum.allFinite() || !box.Maximum.allFinite() || !(box.Minimum.array() < box.Maximum.array()).all())
    {
      throw std::invalid_argument("SegmentFromSeeds: the ROI " + Format(box.Minimum) + " - " + Format(box.Maximum) +
        " mm is empty or not finite (each minimum must be below its maximum)");
    }
  }
  else
  {
    box.Minimum = box.Maximum = options.ForegroundSeeds.front();
    for (const auto& s : options.ForegroundSeeds)
    {
      box.Minimum = box.Minimum.cwiseMin(s);
      box.Maximum = box.Maximum.cwiseMax(s);
    }
    box.Minimum.array() -= options.DefaultRoiMargin;
    box.Maximum.array() += options.DefaultRoiMargin;
  }
  for (const auto& s : options.ForegroundSeeds)
  {
    if ((s.array() < box.Minimum.array()).any() || (s.array() > box.Maximum.array()).any())
      throw std::invalid_argument("SegmentFromSeeds: foreground seed " + Format(s) + " mm is outside the ROI");
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (int c = 0; c < 8; ++c)
  {
    const Eigen::Vector3d corner((c & 1) ? box.Maximum.x() : box.Minimum.x(), (c & 2) ? box.Maximum.y() : box.Minimum.y(),
      (c & 4) ? box.Maximum.z() : box.Minimum.z());
    const Eigen::Vector3d ijk = RasToIjk(ijkToRas, corner);
    lo = lo.cwiseMin(ijk);
    hi = hi.cwiseMax(ijk);
  }
  SeededSegmentationResult result;
  for (int a = 0; a < 3; ++a)
  {
    result.RoiExtent[2 * a] = std::max(0, static_cast<int>(std::ceil(lo[a] - 1e-9)));
    result.RoiExtent[2 * a + 1] = std::min(dims[a] - 1, static_cast<int>(std::floor(hi[a] + 1e-9)));
    if (result.RoiExtent[2 * a + 1] - result.RoiExtent[2 * a] < 2)
      throw std::invalid_argument("SegmentFromSeeds: the ROI holds fewer than three voxels along axis " + std::to_string(a));
  }
  const std::array<int, 6>& ext = result.RoiExtent;

  RoiProblem p;
  for (int a = 0; a < 3; ++a)
  {
    p.Size[a] = ext[2 * a + 1] - ext[2 * a] + 1;
    p.Spacing[a] = ijkToRas.block<3, 1>(0, a).norm();
  }
  result.RoiVoxels = p.Count();
  Report(options, 0.0, "smoothing");
  p.Smoothed.resize(p.Count());
  for (int k = 0; k < p.Size[2]; ++k)
    for (int j = 0; j < p.Size[1]; ++j)
      for (int i = 0; i < p.Size[0]; ++i)
        p.Smoothed[p.Index(i, j, k)] = static_cast<float>(rawValue(i + ext[0], j + ext[2], k + ext[4]));
  for (int a = 0; a < 3; ++a)
    SmoothAxis(p.Smoothed, p.Size, a, options.SmoothingSigma / p.Spacing[a]);
  Report(options, 0.1, "seeds");

  // Background: outside the RAS box (oblique grids), the ROI border, the HU rules.
  p.Seeds.assign(p.Count(), Unknown);
  for (int k = 0; k < p.Size[2]; ++k)
  {
    for (int j = 0; j < p.Size[1]; ++j)
    {
      for (int i = 0; i < p.Size[0]; ++i)
      {
        const long long v = p.Index(i, j, k);
        const double hu = p.Smoothed[v];
        const Eigen::Vector3d ras = IjkToRas(ijkToRas, Eigen::Vector3d(i + ext[0], j + ext[2], k + ext[4]));
        const bool border = i == 0 || j == 0 || k == 0 || i == p.Size[0] - 1 || j == p.Size[1] - 1 || k == p.Size[2] - 1;
        const bool outsideBox = (ras.array() < box.Minimum.array() - 1e-6).any() || (ras.array() > box.Maximum.array() + 1e-6).any();
        if (border || outsideBox || hu < options.HuMinimum || hu > options.HuMaximum ||
          hu < options.BackgroundBelowHu || hu > options.BackgroundAboveHu)
          p.Seeds[v] = Background;
      }
    }
  }
  auto paint = [&](const Eigen::Vector3i& centre, std::uint8_t value) {
    int reach[3];
    for (int a = 0; a < 3; ++a)
      reach[a] = static_cast<int>(std::floor(options.SeedRadius / p.Spacing[a]));
    const Eigen::Vector3d centreRas = IjkToRas(ijkToRas, centre.cast<double>());
    for (int dk = -reach[2]; dk <= reach[2]; ++dk)
      for (int dj = -reach[1]; dj <= reach[1]; ++dj)
        for (int di = -reach[0]; di <= reach[0]; ++di)
        {
          const int i = centre[0] + di - ext[0], j = centre[1] + dj - ext[2], k = centre[2] + dk - ext[4];
          if (i <= 0 || j <= 0 || k <= 0 || i >= p.Size[0] - 1 || j >= p.Size[1] - 1 || k >= p.Size[2] - 1)
            continue;
          const Eigen::Vector3d ras = IjkToRas(ijkToRas, Eigen::Vector3d(i + ext[0], j + ext[2], k + ext[4]));
          if ((ras - centreRas).norm() > options.SeedRadius + 1e-9)
            continue;
          p.Seeds[p.Index(i, j, k)] = value;
        }
  };
  for (const auto& v : background)
    paint(v, Background);
  for (const auto& v : foreground)
  {
    const int i = v[0] - ext[0], j = v[1] - ext[2], k = v[2] - ext[4];
    if (i <= 0 || j <= 0 || k <= 0 || i >= p.Size[0] - 1 || j >= p.Size[1] - 1 || k >= p.Size[2] - 1)
    {
      throw std::invalid_argument("SegmentFromSeeds: foreground seed " + Format(IjkToRas(ijkToRas, v.cast<double>())) +
        " mm lies on the ROI border");
    }
    // Grow the click into the similar voxels around it (6-connected, within the radius).
    const long long start = p.Index(i, j, k);
    const double seedHu = p.Smoothed[start];
    const Eigen::Vector3d centre = IjkToRas(ijkToRas, v.cast<double>());
    p.Seeds[start] = Foreground;
    std::vector<long long> stack = { start };
    std::vector<bool> visited(p.Count(), false);
    visited[start] = true;
    while (!stack.empty())
    {
      const long long at = stack.back();
      stack.pop_back();
      const int ai = static_cast<int>(at % p.Size[0]);
      const int aj = static_cast<int>((at / p.Size[0]) % p.Size[1]);
      const int ak = static_cast<int>(at / (static_cast<long long>(p.Size[0]) * p.Size[1]));
      const int offsets[6][3] = { { -1, 0, 0 }, { 1, 0, 0 }, { 0, -1, 0 }, { 0, 1, 0 }, { 0, 0, -1 }, { 0, 0, 1 } };
      for (const auto& o : offsets)
      {
        const int ni = ai + o[0], nj = aj + o[1], nk = ak + o[2];
        if (ni <= 0 || nj <= 0 || nk <= 0 || ni >= p.Size[0] - 1 || nj >= p.Size[1] - 1 || nk >= p.Size[2] - 1)
          continue;
        const long long u = p.Index(ni, nj, nk);
        if (visited[u])
          continue;
        visited[u] = true;
        const Eigen::Vector3d ras = IjkToRas(ijkToRas, Eigen::Vector3d(ni + ext[0], nj + ext[2], nk + ext[4]));
        if (p.Seeds[u] == Background || (ras - centre).norm() > options.SeedRadius ||
          std::abs(p.Smoothed[u] - seedHu) > options.SeedToleranceHu)
          continue;
        p.Seeds[u] = Foreground;
        stack.push_back(u);
      }
    }
  }

  Report(options, 0.2, SegmentationMethodName(options.Method));
  std::vector<bool> inside = options.Method == SegmentationMethod::RandomWalker
    ? SolveRandomWalker(p, options, result.Iterations, result.Residual)
    : SolveLevelSet(p, options, result.Iterations, result.Residual);
  Report(options, 0.9, "connected component");

  // Keep what is connected (6-neighbourhood) to a foreground seed voxel.
  std::vector<bool> kept(p.Count(), false);
  std::deque<long long> queue;
  for (const auto& v : foreground)
  {
    const long long index = p.Index(v[0] - ext[0], v[1] - ext[2], v[2] - ext[4]);
    if (inside[index] && !kept[index])
    {
      kept[index] = true;
      queue.push_back(index);
    }
  }
  while (!queue.empty())
  {
    const long long v = queue.front();
    queue.pop_front();
    const int i = static_cast<int>(v % p.Size[0]);
    const int j = static_cast<int>((v / p.Size[0]) % p.Size[1]);
    const int k = static_cast<int>(v / (static_cast<long long>(p.Size[0]) * p.Size[1]));
    const int offsets[6][3] = { { -1, 0, 0 }, { 1, 0, 0 }, { 0, -1, 0 }, { 0, 1, 0 }, { 0, 0, -1 }, { 0, 0, 1 } };
    for (const auto& o : offsets)
    {
      const int ni = i + o[0], nj = j + o[1], nk = k + o[2];
      if (ni < 0 || nj < 0 || nk < 0 || ni >= p.Size[0] || nj >= p.Size[1] || nk >= p.Size[2])
        continue;
      const long long u = p.Index(ni, nj, nk);
      if (inside[u] && !kept[u] && p.Seeds[u] != Background)
      {
        kept[u] = true;
        queue.push_back(u);
      }
    }
  }

  auto labels = vtkSmartPointer<vtkImageData>::New();
  labels->SetDimensions(dims);
  labels->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  auto* out = static_cast<unsigned char*>(labels->GetScalarPointer());
  std::fill(out, out + static_cast<long long>(dims[0]) * dims[1] * dims[2], 0);
  for (int k = 0; k < p.Size[2]; ++k)
    for (int j = 0; j < p.Size[1]; ++j)
      for (int i = 0; i < p.Size[0]; ++i)
        if (kept[p.Index(i, j, k)])
        {
          out[(static_cast<long long>(k + ext[4]) * dims[1] + (j + ext[2])) * dims[0] + (i + ext[0])] = 1;
          ++result.VoxelCount;
        }
  if (result.VoxelCount == 0)
  {
    throw std::runtime_error(std::string("SegmentFromSeeds: the ") + SegmentationMethodName(options.Method) +
      " segmentation is empty: the seeds may lie outside the HU window or next to a strong edge");
  }
  result.LabelMap = labels;
  result.VolumeMl = result.VoxelCount * VoxelVolume(ijkToRas) / 1000.0;
  Report(options, 1.0, "done");
  return result;
}

} // namespace lapnav::segmentation
