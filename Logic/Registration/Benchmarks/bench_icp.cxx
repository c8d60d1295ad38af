// bench_icp: our ICP variants side by side, in one process, with VTK's
// vtkIterativeClosestPointTransform (what NifTK and SlicerIGT use) and
// Open3D's point-to-plane RegistrationICP on the two cases:
//   (a) 200 points from half of the kidney, 0.5 mm noise, 12 deg and 8 mm away;
//   (b) 50 000 points on the liver surface, the same noise and perturbation.
// Prints per case the median time per registration and the mean TRE at the
// targets, with ratios to both anchors; then closest-point locator timings
// and the capture range of each variant.
#include "ClosestPointLocators.h"
#include "IterativeClosestPoint.h"
#include "Open3DAnchor.h"
#include "RegistrationTestData.h"
#include "RegistrationVtk.h"

#include <vtkCellArray.h>
#include <vtkCellLocator.h>
#include <vtkGenericCell.h>
#include <vtkIterativeClosestPointTransform.h>
#include <vtkLandmarkTransform.h>
#include <vtkMatrix4x4.h>
#include <vtkPoints.h>
#include <vtkStaticCellLocator.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <thread>

using namespace lapnav::registration;

namespace
{
constexpr int MaximumIterations = 50;
constexpr double Open3DMaximumDistance = 10.0; // mm; Open3D needs a finite search radius

double Seconds(const std::function<void()>& work)
{
  const auto start = std::chrono::steady_clock::now();
  work();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

vtkSmartPointer<vtkPolyData> ToPolyData(const Points& points, const std::vector<std::array<int, 3>>& triangles)
{
  auto polyData = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> vtkpoints;
  vtkpoints->SetDataTypeToDouble();
  for (const auto& p : points)
    vtkpoints->InsertNextPoint(p.data());
  polyData->SetPoints(vtkpoints);
  if (!triangles.empty())
  {
    vtkNew<vtkCellArray> polys;
    for (const auto& t : triangles)
    {
      const vtkIdType ids[3] = { t[0], t[1], t[2] };
      polys->InsertNextCell(3, ids);
    }
    polyData->SetPolys(polys);
  }
  return polyData;
}

Eigen::Matrix4d VtkIcp(const Points& moving, vtkPolyData* target)
{
  const auto source = ToPolyData(moving, {});
  vtkNew<vtkIterativeClosestPointTransform> icp;
  icp->SetSource(source);
  icp->SetTarget(target);
  icp->GetLandmarkTransform()->SetModeToRigidBody();
  icp->SetMaximumNumberOfIterations(MaximumIterations);
  icp->SetMaximumNumberOfLandmarks(static_cast<int>(moving.size()));
  icp->StartByMatchingCentroidsOff();
  icp->Modified();
  icp->Update();
  return FromVtkMatrix(icp->GetMatrix());
}

struct Method
{
  std::string name;
  std::function<std::optional<Eigen::Matrix4d>(const Points&)> run;
  int repeats; ///< how many trials to time (VTK is slow on case b)
};

struct Row
{
  std::string name;
  double seconds = 0; ///< median per registration
  double tre = 0;     ///< mean over trials, mm
  double worst = 0;   ///< max over trials, mm
  int trials = 0;
  bool available = true;
};

struct Case
{
  std::string title;
  std::vector<Points> moving; ///< per trial
  std::vector<Eigen::Matrix4d> start;
  Points targets;
};

Case MakeCase(const std::string& title, const Surface& mesh, size_t count, int trials, unsigned seed,
              const std::function<bool(const Eigen::Vector3d&)>& keep)
{
  Case c;
  c.title = title;
  c.targets = regtest::PoleTargets(mesh);
  std::mt19937_64 random(seed);
  for (int t = 0; t < trials; ++t)
  {
    const Points truth = regtest::SampleSurface(mesh, count, 0.5, random, keep);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : truth)
      centroid += p / static_cast<double>(truth.size());
    const Eigen::Matrix4d start = regtest::RandomPose(random, 12.0, 8.0, centroid);
    c.moving.push_back(TransformPoints(start, truth));
    c.start.push_back(start);
  }
  return c;
}

// Trials outer, methods inner: every method runs under the same machine load,
// so the ratios hold even when other work shares the cores.
std::vector<Row> RunCase(const Case& c, const std::vector<Method>& methods)
{
  std::vector<Row> rows(methods.size());
  std::vector<std::vector<double>> times(methods.size());
  std::vector<double> sums(methods.size(), 0.0);
  for (size_t m = 0; m < methods.size(); ++m)
  {
    rows[m].name = methods[m].name;
  }
  for (size_t t = 0; t < c.moving.size(); ++t)
  {
    for (size_t m = 0; m < methods.size(); ++m)
    {
      Row& row = rows[m];
      if (!row.available || static_cast<int>(t) >= methods[m].repeats)
      {
        continue;
      }
      std::optional<Eigen::Matrix4d> transform;
      times[m].push_back(Seconds([&] { transform = methods[m].run(c.moving[t]); }));
      if (!transform)
      {
        row.available = false;
        continue;
      }
      const double e = regtest::TargetError(*transform * c.start[t], Eigen::Matrix4d::Identity(), c.targets);
      sums[m] += e;
      row.worst = std::max(row.worst, e);
      ++row.trials;
    }
  }
  for (size_t m = 0; m < methods.size(); ++m)
  {
    if (rows[m].available && rows[m].trials > 0)
    {
      rows[m].seconds = regtest::Quantile(times[m], 0.5);
      rows[m].tre = sums[m] / rows[m].trials;
    }
  }
  return rows;
}

void PrintRows(const Case& c, const std::vector<Row>& rows)
{
  const Row* vtk = nullptr;
  const Row* open3d = nullptr;
  for (const Row& r : rows)
  {
    if (r.name.rfind("VTK", 0) == 0)
      vtk = &r;
    // Open3D's OpenMP threads suffer badly when other work shares the cores:
    // its faster configuration is the anchor.
    if (r.name.rfind("Open3D", 0) == 0 && r.available && (!open3d || r.seconds < open3d->seconds))
      open3d = &r;
  }
  std::printf("\n%s\n", c.title.c_str());
  if (open3d)
    std::printf("Open3D anchor: \"%s\" (the faster Open3D configuration in this run)\n", open3d->name.c_str());
  std::printf("| method | trials | time/registration | mean TRE | max TRE | speed-up vs VTK | speed-up vs Open3D | TRE / Open3D TRE |\n");
  std::printf("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  for (const Row& r : rows)
  {
    if (!r.available)
    {
      std::printf("| %s | - | not found | - | - | - | - | - |\n", r.name.c_str());
      continue;
    }
    char vs[32] = "-", vo[32] = "-", to[32] = "-";
    if (vtk)
      std::snprintf(vs, sizeof vs, "%.1fx", vtk->seconds / r.seconds);
    if (open3d)
    {
      std::snprintf(vo, sizeof vo, "%.2fx", open3d->seconds / r.seconds);
      std::snprintf(to, sizeof to, "%.2f", r.tre / open3d->tre);
    }
    std::printf("| %s | %d | %.3f ms | %.3f mm | %.3f mm | %s | %s | %s |\n", r.name.c_str(), r.trials, 1e3 * r.seconds,
                r.tre, r.worst, vs, vo, to);
  }
  std::fflush(stdout);
}

std::vector<Method> Methods(const Surface& mesh, vtkPolyData* target, int vtkRepeats, int repeats)
{
  auto ours = [&mesh](IcpMethod method, int threads) {
    return [&mesh, method, threads](const Points& moving) -> std::optional<Eigen::Matrix4d> {
      IcpOptions options;
      options.method = method;
      options.maximumIterations = MaximumIterations;
      options.threads = threads;
      return RegisterIcp(moving, mesh, options).transform;
    };
  };
  std::vector<Method> methods = {
    { "LapNav point-to-point (vertices)", ours(IcpMethod::PointToPoint, 1), repeats },
    { "LapNav point-to-plane", ours(IcpMethod::PointToPlane, 1), repeats },
    { "LapNav point-to-plane, 2 threads", ours(IcpMethod::PointToPlane, 2), repeats },
    { "LapNav point-to-surface", ours(IcpMethod::PointToSurface, 1), repeats },
    { "LapNav point-to-surface, 2 threads", ours(IcpMethod::PointToSurface, 2), repeats },
    { "VTK vtkIterativeClosestPointTransform", [target](const Points& moving) -> std::optional<Eigen::Matrix4d> { return VtkIcp(moving, target); }, vtkRepeats },
    { "Open3D point-to-plane", [&mesh](const Points& moving) {
        return benchicp::Open3DPointToPlane(moving, mesh.points, mesh.normals, Open3DMaximumDistance, MaximumIterations);
      }, repeats },
    { "Open3D point-to-plane, 1 thread", [&mesh](const Points& moving) {
        return benchicp::Open3DPointToPlane(moving, mesh.points, mesh.normals, Open3DMaximumDistance, MaximumIterations, 1);
      }, repeats },
  };
  return methods;
}

void LocatorTimings(const Surface& mesh, const Points& queries)
{
  std::printf("\nClosest-point locators on the liver mesh (%zu triangles), %zu queries on and near the surface\n",
              mesh.triangles.size(), queries.size());
  std::printf("| locator | build | per query |\n| --- | ---: | ---: |\n");
  const auto polyData = ToPolyData(mesh.points, mesh.triangles);
  double checksum = 0;
  {
    std::unique_ptr<TriangleLocator> locator;
    const double build = Seconds([&] { locator = std::make_unique<TriangleLocator>(mesh.points, mesh.triangles); });
    const double query = Seconds([&] {
      for (const auto& q : queries)
        checksum += locator->Closest(q).squaredDistance;
    });
    std::printf("| LapNav TriangleLocator (AABB tree) | %.2f ms | %.3f us |\n", 1e3 * build, 1e6 * query / queries.size());
  }
  for (int k = 0; k < 2; ++k)
  {
    vtkSmartPointer<vtkAbstractCellLocator> locator;
    if (k == 0)
      locator = vtkSmartPointer<vtkStaticCellLocator>::New();
    else
      locator = vtkSmartPointer<vtkCellLocator>::New();
    locator->SetDataSet(polyData);
    const double build = Seconds([&] { locator->BuildLocator(); });
    vtkNew<vtkGenericCell> cell;
    double closest[3], d2;
    vtkIdType cellId;
    int subId;
    const double query = Seconds([&] {
      for (const auto& q : queries)
      {
        locator->FindClosestPoint(q.data(), closest, cell, cellId, subId, d2);
        checksum += d2;
      }
    });
    std::printf("| VTK %s | %.2f ms | %.3f us |\n", k == 0 ? "vtkStaticCellLocator" : "vtkCellLocator", 1e3 * build,
                1e6 * query / queries.size());
  }
  {
    std::unique_ptr<PointLocator> locator;
    const double build = Seconds([&] { locator = std::make_unique<PointLocator>(mesh.points); });
    const double query = Seconds([&] {
      for (const auto& q : queries)
        checksum += locator->Nearest(q).squaredDistance;
    });
    std::printf("| LapNav PointLocator (nanoflann k-d tree, vertices) | %.2f ms | %.3f us |\n", 1e3 * build,
                1e6 * query / queries.size());
  }
  std::printf("(checksum %.3f)\n", checksum);
}

void CaptureRange(const Surface& kidney, const std::function<bool(const Eigen::Vector3d&)>& keep)
{
  const int trials = 100;
  const double angles[] = { 5, 10, 15, 20, 30, 45, 60, 90 };
  std::printf("\nCapture range on case (a) (kidney half, 200 points, 0.5 mm noise, 10 mm offset, %d trials per angle):\n"
              "share of trials with TRE < 0.5 mm / < 2 mm\n",
              trials);
  std::printf("| start rotation | point-to-point | point-to-plane | point-to-surface | VTK |\n| ---: | ---: | ---: | ---: | ---: |\n");
  const auto target = ToPolyData(kidney.points, kidney.triangles);
  const Points targets = regtest::PoleTargets(kidney);
  for (double angle : angles)
  {
    std::mt19937_64 random(static_cast<unsigned>(angle * 7 + 1));
    int good[4][2] = {};
    for (int t = 0; t < trials; ++t)
    {
      const Points truth = regtest::SampleSurface(kidney, 200, 0.5, random, keep);
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const auto& p : truth)
        centroid += p / 200.0;
      const Eigen::Matrix4d start = regtest::RandomPose(random, angle, 10.0, centroid);
      const Points moving = TransformPoints(start, truth);
      for (int m = 0; m < 4; ++m)
      {
        Eigen::Matrix4d transform;
        if (m < 3)
        {
          IcpOptions options;
          options.method = static_cast<IcpMethod>(m);
          options.maximumIterations = 200;
          transform = RegisterIcp(moving, kidney, options).transform;
        }
        else
        {
          transform = VtkIcp(moving, target);
        }
        const double e = regtest::TargetError(transform * start, Eigen::Matrix4d::Identity(), targets);
        good[m][0] += e < 0.5;
        good[m][1] += e < 2.0;
      }
    }
    std::printf("| %.0f deg |", angle);
    for (int m = 0; m < 4; ++m)
      std::printf(" %d %% / %d %% |", 100 * good[m][0] / trials, 100 * good[m][1] / trials);
    std::printf("\n");
    std::fflush(stdout);
  }
}
} // namespace

int main(int argc, char** argv)
{
  bool quick = false;
  bool capture = true;
  for (int i = 1; i < argc; ++i)
  {
    if (std::strcmp(argv[i], "--quick") == 0)
      quick = true;
    else if (std::strcmp(argv[i], "--no-capture-range") == 0)
      capture = false;
    else
    {
      std::fprintf(stderr, "usage: bench_icp [--quick] [--no-capture-range]\n");
      return 2;
    }
  }
  const std::string kidneyPath = regtest::SharedDataPath("sksvtk_kidney/kidney.vtk");
  const std::string liverPath = regtest::SharedDataPath("sksvtk_liver_models/liver.vtk");
  if (kidneyPath.empty() || liverPath.empty())
  {
    std::printf("bench_icp: shared data sets missing (../shared/data/sksvtk_kidney, sksvtk_liver_models): skipped\n");
    return 0;
  }
  const std::string open3d = benchicp::Open3DVersion();
  std::printf("bench_icp: %u hardware threads; %s; maximum %d iterations for every method; methods interleaved trial by trial\n",
              std::thread::hardware_concurrency(), open3d.empty() ? "Open3D was not found (anchor skipped)" : open3d.c_str(),
              MaximumIterations);

  Surface kidney = regtest::LoadSurface(kidneyPath);
  kidney.normals = ComputeVertexNormals(kidney.points, kidney.triangles);
  Surface liver = regtest::LoadSurface(liverPath);
  liver.normals = ComputeVertexNormals(liver.points, liver.triangles);
  const regtest::Frame kidneyFrame = regtest::PrincipalFrame(kidney.points);
  // The exposed half: below the kidney's centroid along the file's y axis (its thinnest extent).
  const auto kidneyHalf = [&](const Eigen::Vector3d& p) { return p.y() < kidneyFrame.centroid.y(); };

  const Case a = MakeCase("(a) kidney: 200 points from one half, 0.5 mm noise, 12 deg and 8 mm away", kidney, 200,
                          quick ? 10 : 50, 11, kidneyHalf);
  const auto kidneyTarget = ToPolyData(kidney.points, kidney.triangles);
  PrintRows(a, RunCase(a, Methods(kidney, kidneyTarget, quick ? 5 : 20, quick ? 10 : 50)));

  const Case b = MakeCase("(b) liver: 50 000 points on the whole surface, 0.5 mm noise, 12 deg and 8 mm away", liver, 50000,
                          quick ? 2 : 5, 12, [](const Eigen::Vector3d&) { return true; });
  const auto liverTarget = ToPolyData(liver.points, liver.triangles);
  PrintRows(b, RunCase(b, Methods(liver, liverTarget, quick ? 1 : 2, quick ? 2 : 5)));

  std::mt19937_64 random(13);
  LocatorTimings(liver, regtest::SampleSurface(liver, 50000, 2.0, random, [](const Eigen::Vector3d&) { return true; }));
  if (capture && !quick)
    CaptureRange(kidney, kidneyHalf);
  return 0;
}
