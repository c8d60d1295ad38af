// ICP (point-to-point, point-to-plane, point-to-surface) against known poses:
// exact recovery on synthetic data, refusals, trimming, stop reasons, and the
// issue's accuracy check on the kidney and the Stanford bunny.
#include "ClosestPointLocators.h"
#include "HiddenSurfaceRemoval.h"
#include "IterativeClosestPoint.h"
#include "RegistrationTestData.h"

#include <gtest/gtest.h>

#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <cmath>
#include <cstdio>
#include <random>

using namespace lapnav::registration;

#define REGISTRATION_REQUIRE_SHARED_DATA(var, relative)                                    \
  const std::string var = regtest::SharedDataPath(relative);                               \
  if (var.empty())                                                                         \
  {                                                                                        \
    GTEST_SKIP() << "shared data set missing: ../shared/data/" << relative;                \
  }

namespace
{
// A closed, bumpy, asymmetric surface (a deformed UV sphere, outward triangles)
// with a known analytic shape, so ICP has a unique answer.
Surface BumpyBlob(int rings = 40, int segments = 80)
{
  auto radius = [](double theta, double phi) {
    return 40.0 * (1.0 + 0.25 * std::sin(2.0 * theta) * std::cos(3.0 * phi) + 0.15 * std::cos(theta));
  };
  return regtest::UvSurface(rings, segments, [&](double theta, double phi) {
    const double r = radius(theta, phi);
    return Eigen::Vector3d(r * std::sin(theta) * std::cos(phi) * 1.4, r * std::sin(theta) * std::sin(phi),
      r * std::cos(theta));
  });
}

IcpOptions Options(IcpMethod method)
{
  IcpOptions options;
  options.method = method;
  options.maximumIterations = 200;
  return options;
}
} // namespace

TEST(ClosestPointLocators, ClosestPointOnTriangleRegions)
{
  const Eigen::Vector3d a(0, 0, 0), b(10, 0, 0), c(0, 10, 0);
  struct Case
  {
    Eigen::Vector3d query, expected;
  };
  const Case cases[] = {
    { { 2, 3, 5 }, { 2, 3, 0 } },     // above the face
    { { -4, -3, 1 }, { 0, 0, 0 } },   // vertex a region
    { { 15, -2, -1 }, { 10, 0, 0 } }, // vertex b region
    { { -1, 14, 2 }, { 0, 10, 0 } },  // vertex c region
    { { 5, -7, 3 }, { 5, 0, 0 } },    // edge ab
    { { -6, 4, 0 }, { 0, 4, 0 } },    // edge ac
    { { 8, 8, 4 }, { 5, 5, 0 } },     // edge bc
  };
  for (const Case& k : cases)
    EXPECT_LT((ClosestPointOnTriangle(k.query, a, b, c) - k.expected).norm(), 1e-12) << k.query.transpose();
  // A degenerate (zero-area) triangle falls back to its edges.
  EXPECT_LT((ClosestPointOnTriangle({ 5, 3, 0 }, a, b, { 20, 0, 0 }) - Eigen::Vector3d(5, 0, 0)).norm(), 1e-12);
}

TEST(ClosestPointLocators, MatchBruteForceWithAndWithoutHints)
{
  const Surface blob = BumpyBlob(20, 30);
  const PointLocator points(blob.points);
  const TriangleLocator triangles(blob.points, blob.triangles);
  std::mt19937_64 random(5);
  std::uniform_real_distribution<double> uniform(-80, 80);
  std::uniform_int_distribution<int> anyTriangle(0, static_cast<int>(blob.triangles.size()) - 1);
  std::uniform_int_distribution<int> anyPoint(0, static_cast<int>(blob.points.size()) - 1);
  for (int k = 0; k < 300; ++k)
  {
    const Eigen::Vector3d q(uniform(random), uniform(random), uniform(random));
    double bestPoint = 1e300, bestTriangle = 1e300;
    for (const auto& p : blob.points)
      bestPoint = std::min(bestPoint, (p - q).squaredNorm());
    for (const auto& t : blob.triangles)
      bestTriangle = std::min(bestTriangle, (ClosestPointOnTriangle(q, blob.points[t[0]], blob.points[t[1]], blob.points[t[2]]) - q).squaredNorm());
    for (int hint : { -1, anyPoint(random) })
      EXPECT_DOUBLE_EQ(points.Nearest(q, hint).squaredDistance, bestPoint);
    for (int hint : { -1, anyTriangle(random) })
      EXPECT_NEAR(triangles.Closest(q, hint).squaredDistance, bestTriangle, 1e-9);
  }
}

class IcpSynthetic : public ::testing::TestWithParam<IcpMethod>
{
};

TEST_P(IcpSynthetic, RecoversPoseOfNoiseFreeVertices)
{
  const Surface blob = BumpyBlob();
  std::mt19937_64 random(17);
  const Eigen::Matrix4d perturbation = regtest::RandomPose(random, 10.0, 5.0, Eigen::Vector3d::Zero());
  // Moving points are fixed vertices put somewhere else: the exact answer is the inverse.
  Points moving;
  for (size_t i = 0; i < blob.points.size(); i += 3)
    moving.push_back(TransformPoint(perturbation, blob.points[i]));
  IcpOptions options = Options(GetParam());
  options.relativeRmsTolerance = 0.0;
  options.rotationTolerance = 1e-9;
  options.translationTolerance = 1e-9;
  const IcpResult result = RegisterIcp(moving, blob, options);
  EXPECT_LT((result.transform * perturbation - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-6) << result.message;
  EXPECT_LT(result.rms, 1e-6);
  EXPECT_DOUBLE_EQ(result.inlierFraction, 1.0);
  EXPECT_EQ(result.residuals.size(), moving.size());
  EXPECT_NE(result.stopReason, IcpStopReason::MaximumIterations) << result.message;
}

INSTANTIATE_TEST_SUITE_P(Methods, IcpSynthetic,
                         ::testing::Values(IcpMethod::PointToPoint, IcpMethod::PointToPlane, IcpMethod::PointToSurface),
                         [](const ::testing::TestParamInfo<IcpMethod>& info) {
                           switch (info.param)
                           {
                             case IcpMethod::PointToPoint: return std::string("PointToPoint");
                             case IcpMethod::PointToPlane: return std::string("PointToPlane");
                             default: return std::string("PointToSurface");
                           }
                         });

TEST(IterativeClosestPoint, AccelerationSavesIterationsNotAccuracy)
{
  const Surface blob = BumpyBlob();
  std::mt19937_64 random(31);
  const Points points = regtest::SampleSurface(blob, 500, 0.3, random, [](const Eigen::Vector3d& c) { return c.x() > 0.0; });
  const Eigen::Matrix4d perturbation = regtest::RandomPose(random, 12.0, 6.0, Eigen::Vector3d(30, 0, 0));
  const Points moving = TransformPoints(perturbation, points);
  const Points targets = { { 0, 0, 0 }, { 50, 0, 0 }, { 0, 40, 20 } };
  for (IcpMethod method : { IcpMethod::PointToPoint, IcpMethod::PointToSurface })
  {
    IcpOptions plain = Options(method);
    plain.maximumIterations = 1000;
    plain.accelerate = false;
    IcpOptions fast = plain;
    fast.accelerate = true;
    const IcpResult slow = RegisterIcp(moving, blob, plain);
    const IcpResult quick = RegisterIcp(moving, blob, fast);
    // Point-to-point against vertices snaps from vertex to vertex: its steps rarely line up, so it gains less.
    if (method == IcpMethod::PointToSurface)
      EXPECT_LT(quick.iterations, slow.iterations / 2) << ToString(method);
    else
      EXPECT_LE(quick.iterations, slow.iterations) << ToString(method);
    EXPECT_LE(quick.rms, slow.rms * 1.001) << ToString(method);
    EXPECT_LT(regtest::TargetError(quick.transform, slow.transform, targets), 0.02) << ToString(method);
    std::printf("[ ACCEL    ] %s: %d iterations plain, %d accelerated\n", ToString(method).c_str(), slow.iterations,
                quick.iterations);
  }
}

TEST(IterativeClosestPoint, IterationCallbackSeesEveryUpdateAndChangesNothing)
{
  const Surface blob = BumpyBlob();
  std::mt19937_64 random(7);
  const Points points = regtest::SampleSurface(blob, 300, 0.2, random, [](const Eigen::Vector3d&) { return true; });
  const Points moving = TransformPoints(regtest::RandomPose(random, 8.0, 4.0, Eigen::Vector3d(0, 0, 0)), points);
  IcpOptions options = Options(IcpMethod::PointToSurface);
  const IcpResult silent = RegisterIcp(moving, blob, options);
  std::vector<int> seen;
  std::vector<double> rms;
  options.iterationCallback = [&](int iterations, double r) {
    seen.push_back(iterations);
    rms.push_back(r);
  };
  const IcpResult reported = RegisterIcp(moving, blob, options);
  ASSERT_EQ(static_cast<int>(seen.size()), reported.iterations);
  for (size_t i = 0; i < seen.size(); ++i)
  {
    EXPECT_EQ(seen[i], static_cast<int>(i) + 1);
    EXPECT_TRUE(std::isfinite(rms[i]) && rms[i] >= 0.0);
  }
  // The first update starts from the perturbed pose, the last near the optimum.
  EXPECT_GT(rms.front(), rms.back());
  EXPECT_EQ(reported.iterations, silent.iterations);
  EXPECT_EQ(reported.transform, silent.transform);
}

TEST(IterativeClosestPoint, SimilarityRecoversScale)
{
  const Surface blob = BumpyBlob();
  std::mt19937_64 random(21);
  Eigen::Matrix4d perturbation = regtest::RandomPose(random, 5.0, 2.0, Eigen::Vector3d::Zero());
  perturbation.topLeftCorner<3, 3>() *= 1.08;
  Points moving;
  for (size_t i = 0; i < blob.points.size(); i += 2)
    moving.push_back(TransformPoint(perturbation, blob.points[i]));
  for (IcpMethod method : { IcpMethod::PointToPoint, IcpMethod::PointToPlane, IcpMethod::PointToSurface })
  {
    IcpOptions options = Options(method);
    options.similarity = true;
    const IcpResult result = RegisterIcp(moving, blob, options);
    EXPECT_NEAR(result.scale, 1.0 / 1.08, 1e-4) << ToString(method) << ": " << result.message;
    EXPECT_LT(result.rms, 0.05) << ToString(method);
  }
}

TEST(IterativeClosestPoint, TrimmingAndDistanceLimitIgnoreOutliers)
{
  const Surface blob = BumpyBlob();
  std::mt19937_64 random(8);
  Points points = regtest::SampleSurface(blob, 400, 0.2, random, [](const Eigen::Vector3d&) { return true; });
  // A fifth of the points are 15-25 mm off the surface, as when the pointer slipped off it.
  for (size_t i = 0; i < points.size(); i += 5)
    points[i] += (15.0 + 10.0 * std::uniform_real_distribution<double>(0, 1)(random)) * points[i].normalized();
  const Eigen::Matrix4d perturbation = regtest::RandomPose(random, 6.0, 4.0, Eigen::Vector3d::Zero());
  const Points moving = TransformPoints(perturbation, points);
  const Points targets = { { 0, 0, 0 }, { 40, 0, 0 }, { 0, 30, 10 } };
  IcpOptions plain = Options(IcpMethod::PointToSurface);
  const IcpResult untrimmed = RegisterIcp(moving, blob, plain);
  IcpOptions trimmed = plain;
  trimmed.trimmedFraction = 0.75;
  const IcpResult withTrimming = RegisterIcp(moving, blob, trimmed);
  IcpOptions limited = plain;
  limited.maximumCorrespondenceDistance = 5.0;
  const IcpResult withLimit = RegisterIcp(moving, blob, limited);
  const double errorUntrimmed = regtest::TargetError(untrimmed.transform * perturbation, Eigen::Matrix4d::Identity(), targets);
  const double errorTrimmed = regtest::TargetError(withTrimming.transform * perturbation, Eigen::Matrix4d::Identity(), targets);
  const double errorLimited = regtest::TargetError(withLimit.transform * perturbation, Eigen::Matrix4d::Identity(), targets);
  EXPECT_LT(errorTrimmed, 0.2);
  EXPECT_LT(errorLimited, 0.2);
  EXPECT_GT(errorUntrimmed, 2.0 * errorTrimmed);
  EXPECT_NEAR(withTrimming.inlierFraction, 0.75, 0.01);
  EXPECT_NEAR(withLimit.inlierFraction, 0.8, 0.01);
  size_t flaggedOutliers = 0;
  for (size_t i = 0; i < points.size(); i += 5)
    flaggedOutliers += withLimit.inliers[i] ? 0 : 1;
  EXPECT_EQ(flaggedOutliers, 80u);
  EXPECT_LT(withLimit.rms, 0.5);
}

TEST(IterativeClosestPoint, ReportsWhyItStopped)
{
  const Surface blob = BumpyBlob();
  std::mt19937_64 random(9);
  const Points moving = TransformPoints(regtest::RandomPose(random, 10.0, 20.0, Eigen::Vector3d::Zero()),
                                        regtest::SampleSurface(blob, 300, 0.3, random, [](const Eigen::Vector3d&) { return true; }));
  IcpOptions options = Options(IcpMethod::PointToPoint);
  options.maximumIterations = 2;
  IcpResult result = RegisterIcp(moving, blob, options);
  EXPECT_EQ(result.stopReason, IcpStopReason::MaximumIterations);
  EXPECT_EQ(result.iterations, 2);
  EXPECT_NE(result.message.find("maximum of 2 iterations"), std::string::npos) << result.message;

  options.maximumIterations = 200;
  options.maximumCorrespondenceDistance = 0.01; // 20 mm away: no pair is that close
  result = RegisterIcp(moving, blob, options);
  EXPECT_EQ(result.stopReason, IcpStopReason::TooFewInliers);
  EXPECT_EQ(result.iterations, 0);
  EXPECT_NE(result.message.find("inlier"), std::string::npos) << result.message;
  EXPECT_EQ(result.transform, Eigen::Matrix4d::Identity());

  options.maximumCorrespondenceDistance = std::numeric_limits<double>::infinity();
  options.relativeRmsTolerance = 1e-3;
  result = RegisterIcp(moving, blob, options);
  EXPECT_EQ(result.stopReason, IcpStopReason::ConvergedRms) << result.message;

  // Points on a plane, matched to a plane: point-to-plane cannot fix the in-plane motion.
  Surface plane;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j)
      plane.points.push_back(Eigen::Vector3d(i * 5.0, j * 5.0, 0.0));
  for (int i = 0; i + 1 < 20; ++i)
    for (int j = 0; j + 1 < 20; ++j)
    {
      plane.triangles.push_back({ i * 20 + j, (i + 1) * 20 + j, (i + 1) * 20 + j + 1 });
      plane.triangles.push_back({ i * 20 + j, (i + 1) * 20 + j + 1, i * 20 + j + 1 });
    }
  Points flat;
  for (int k = 0; k < 50; ++k)
    flat.push_back(Eigen::Vector3d(10 + k, 20 + (k % 7) * 3.0, 1.0));
  result = RegisterIcp(flat, plane, Options(IcpMethod::PointToPlane));
  EXPECT_EQ(result.stopReason, IcpStopReason::Degenerate) << result.message;
  EXPECT_NE(result.message.find("degenerate"), std::string::npos);
}

namespace
{
// A wavy sheet 3 mm thick, like a liver's thin edge: a top and a bottom
// surface, outward triangles (top faces up, bottom faces down).
Surface WavySheet()
{
  Surface s;
  const int n = 61;
  auto height = [](double x, double y) { return 4.0 * std::sin(x / 15.0) * std::cos(y / 12.0) + 0.002 * x * y; };
  for (int layer = 0; layer < 2; ++layer)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
      {
        const double x = -60.0 + 2.0 * i, y = -60.0 + 2.0 * j;
        s.points.push_back(Eigen::Vector3d(x, y, height(x, y) - 3.0 * layer));
      }
  for (int layer = 0; layer < 2; ++layer)
    for (int i = 0; i + 1 < n; ++i)
      for (int j = 0; j + 1 < n; ++j)
      {
        const int o = layer * n * n;
        const int a = o + i * n + j, b = o + (i + 1) * n + j, c = o + (i + 1) * n + j + 1, d = o + i * n + j + 1;
        if (layer == 0)
        {
          s.triangles.push_back({ a, b, c });
          s.triangles.push_back({ a, c, d });
        }
        else
        {
          s.triangles.push_back({ a, c, b });
          s.triangles.push_back({ a, d, c });
        }
      }
  return s;
}
} // namespace

TEST(IterativeClosestPoint, HiddenSurfaceRemovalKeepsPointsOffTheFarSide)
{
  // Points seen by a camera above the sheet, starting 4 mm too deep: without
  // hidden-surface removal they lock onto the bottom surface 3 mm below.
  const Surface sheet = WavySheet();
  const Eigen::Vector3d camera(0, 0, 300);
  const Surface top = VisiblePart(sheet, camera);
  ASSERT_EQ(top.triangles.size(), sheet.triangles.size() / 2) << "exactly the top faces look at the camera";
  std::mt19937_64 random(10);
  const Points seen = regtest::SampleSurface(top, 400, 0.3, random, [](const Eigen::Vector3d& c) { return c.head<2>().norm() < 45.0; });
  Eigen::Matrix4d perturbation = regtest::RandomPose(random, 3.0, 0.0, Eigen::Vector3d::Zero());
  perturbation(2, 3) -= 4.0;
  const Points moving = TransformPoints(perturbation, seen);
  const Points targets = { { 0, 0, 0 }, { 40, 20, 0 }, { -30, 30, 0 } };
  for (IcpMethod method : { IcpMethod::PointToPlane, IcpMethod::PointToSurface })
  {
    IcpOptions options = Options(method);
    const IcpResult blind = RegisterIcp(moving, sheet, options);
    options.visibleFrom = camera;
    const IcpResult culled = RegisterIcp(moving, sheet, options);
    options.visibilityRayCasting = true;
    const IcpResult cast = RegisterIcp(moving, sheet, options);
    const double blindError = regtest::TargetError(blind.transform * perturbation, Eigen::Matrix4d::Identity(), targets);
    const double culledError = regtest::TargetError(culled.transform * perturbation, Eigen::Matrix4d::Identity(), targets);
    const double castError = regtest::TargetError(cast.transform * perturbation, Eigen::Matrix4d::Identity(), targets);
    EXPECT_GT(blindError, 2.0) << ToString(method) << ": the test needs a start that fails without culling";
    EXPECT_LT(culledError, 0.2) << ToString(method) << ": " << culled.message;
    EXPECT_LT(castError, 0.2) << ToString(method) << ": " << cast.message;
  }
  // A camera put below the sheet by mistake leaves only the bottom to match.
  IcpOptions below = Options(IcpMethod::PointToSurface);
  below.visibleFrom = Eigen::Vector3d(0, 0, -300);
  EXPECT_GT(regtest::TargetError(RegisterIcp(moving, sheet, below).transform * perturbation, Eigen::Matrix4d::Identity(), targets), 2.0);
  // From inside a closed surface no face looks at the camera: refused.
  const Surface blob = BumpyBlob();
  IcpOptions inside = Options(IcpMethod::PointToSurface);
  inside.visibleFrom = Eigen::Vector3d::Zero();
  try
  {
    RegisterIcp(moving, blob, inside);
    FAIL() << "registered to an empty visible part";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("no part of the fixed surface faces"), std::string::npos) << e.what();
  }
}

struct IcpRefusal
{
  std::string name;
  Points moving;
  Surface fixed;
  IcpOptions options;
  std::string phrase;
};

class IcpRefuses : public ::testing::TestWithParam<IcpRefusal>
{
};

TEST_P(IcpRefuses, WithMessage)
{
  const IcpRefusal& c = GetParam();
  try
  {
    RegisterIcp(c.moving, c.fixed, c.options);
    FAIL() << c.name << ": accepted";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find(c.phrase), std::string::npos) << c.name << ": " << e.what();
  }
}

namespace
{
const Surface Tetra = { { { 0, 0, 0 }, { 10, 0, 0 }, { 0, 10, 0 }, { 0, 0, 10 } }, {}, { { 0, 2, 1 }, { 0, 1, 3 }, { 0, 3, 2 }, { 1, 2, 3 } } };
const Surface TetraCloud = { Tetra.points, {}, {} };
const Points Seven = { { 1, 1, 1 }, { 2, 1, 1 }, { 1, 2, 1 }, { 1, 1, 2 }, { 3, 1, 1 }, { 1, 3, 1 }, { 1, 1, 3 } };
IcpOptions With(IcpMethod method, void (*change)(IcpOptions&) = nullptr)
{
  IcpOptions o;
  o.method = method;
  if (change)
    change(o);
  return o;
}
} // namespace

INSTANTIATE_TEST_SUITE_P(
  BadInput, IcpRefuses,
  ::testing::Values(
    IcpRefusal{ "empty moving", {}, Tetra, With(IcpMethod::PointToPoint), "moving point set is empty" },
    IcpRefusal{ "empty fixed", Seven, Surface{}, With(IcpMethod::PointToPoint), "fixed point set is empty" },
    IcpRefusal{ "two points", { Seven[0], Seven[1] }, Tetra, With(IcpMethod::PointToPoint), "needs at least 3 moving points" },
    IcpRefusal{ "five for plane", { Seven[0], Seven[1], Seven[2], Seven[3], Seven[4] }, Tetra, With(IcpMethod::PointToPlane), "needs at least 6 moving points" },
    IcpRefusal{ "NaN moving", { Seven[0], Seven[1], { 0, std::nan(""), 0 } }, Tetra, With(IcpMethod::PointToPoint), "NaN or infinite" },
    IcpRefusal{ "inf fixed", Seven, Surface{ { { 0, 0, 0 }, { std::numeric_limits<double>::infinity(), 0, 0 } }, {}, {} }, With(IcpMethod::PointToPoint), "NaN or infinite" },
    IcpRefusal{ "surface without triangles", Seven, TetraCloud, With(IcpMethod::PointToSurface), "no triangles" },
    IcpRefusal{ "normal count", Seven, Surface{ Tetra.points, { { 0, 0, 1 } }, {} }, With(IcpMethod::PointToPlane), "1 fixed normals for 4" },
    IcpRefusal{ "cull a bare cloud", Seven, TetraCloud, With(IcpMethod::PointToPoint, [](IcpOptions& o) { o.visibleFrom = Eigen::Vector3d(0, 0, 100); }), "normals or triangles" },
    IcpRefusal{ "trimmed zero", Seven, Tetra, With(IcpMethod::PointToPoint, [](IcpOptions& o) { o.trimmedFraction = 0.0; }), "trimmedFraction" },
    IcpRefusal{ "negative iterations", Seven, Tetra, With(IcpMethod::PointToPoint, [](IcpOptions& o) { o.maximumIterations = -1; }), "maximumIterations" },
    IcpRefusal{ "shearing start", Seven, Tetra, With(IcpMethod::PointToPoint, [](IcpOptions& o) { o.initialTransform(0, 1) = 0.3; }), "initialTransform" },
    IcpRefusal{ "scaled start, rigid", Seven, Tetra, With(IcpMethod::PointToPoint, [](IcpOptions& o) { o.initialTransform.topLeftCorner<3, 3>() *= 2.0; }), "similarity is off" }),
  [](const ::testing::TestParamInfo<IcpRefusal>& info) {
    std::string name = info.param.name;
    for (char& ch : name)
      if (!std::isalnum(static_cast<unsigned char>(ch)))
        ch = '_';
    return name;
  });

// ---------------------------------------------------------------------------
// The check on real meshes: 200 points from one half of the organ
// (the half on the negative side of its thinnest principal axis, oriented to
// +y of the file, i.e. split by the plane of its two longest axes; the other
// half is under the cloth), noise sigma 0.5 mm, a random start up to 15
// degrees (about the points' centroid) and 10 mm away. Success: RMS TRE under
// 0.5 mm over eight targets, four around each pole 10 mm in from its tip.
// Point-to-point against the bare vertices is held to a looser, documented bar:
// it stops in local minima a fraction of the vertex spacing away.

struct RealMeshCase
{
  std::string name;
  std::string dataSet;
  double toMillimetres; ///< the bunny is stored in metres
  IcpMethod method;
  double successTre;  ///< mm
  double successRate; ///< required share of trials under successTre
};

class IcpRealMesh : public ::testing::TestWithParam<RealMeshCase>
{
};

TEST_P(IcpRealMesh, RecoversPoseFromHalfTheSurface)
{
  const RealMeshCase& c = GetParam();
  REGISTRATION_REQUIRE_SHARED_DATA(path, c.dataSet);
  Surface mesh = regtest::LoadSurface(path);
  for (auto& p : mesh.points)
    p *= c.toMillimetres;
  mesh.normals = ComputeVertexNormals(mesh.points, mesh.triangles);
  const regtest::Frame frame = regtest::PrincipalFrame(mesh.points);
  const Eigen::Vector3d thinnest = frame.axes.col(2).y() >= 0.0 ? frame.axes.col(2) : Eigen::Vector3d(-frame.axes.col(2));
  const Points targets = regtest::PoleTargets(mesh);
  const auto exposedHalf = [&](const Eigen::Vector3d& p) { return (p - frame.centroid).dot(thinnest) < 0.0; };

  std::mt19937_64 random(1234);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int trials = 200;
  std::vector<double> tre;
  int successes = 0, underHalfMillimetre = 0;
  int iterations = 0;
  for (int trial = 0; trial < trials; ++trial)
  {
    const Points truePoints = regtest::SampleSurface(mesh, 200, 0.5, random, exposedHalf);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& p : truePoints)
      centroid += p / 200.0;
    const Eigen::Matrix4d start = regtest::RandomPose(random, 15.0 * uniform(random), 10.0 * uniform(random), centroid);
    const IcpResult result = RegisterIcp(TransformPoints(start, truePoints), mesh, Options(c.method));
    const double error = regtest::TargetError(result.transform * start, Eigen::Matrix4d::Identity(), targets);
    tre.push_back(error);
    successes += error < c.successTre ? 1 : 0;
    underHalfMillimetre += error < 0.5 ? 1 : 0;
    iterations += result.iterations;
  }
  const double rate = static_cast<double>(successes) / trials;
  std::printf("[ ICP      ] %s: TRE < 0.5 mm in %.1f %% of %d trials (TRE < %.1f mm in %.1f %%); TRE median %.3f mm, "
              "95th percentile %.3f mm, max %.3f mm; mean iterations %.1f\n",
              c.name.c_str(), 100.0 * underHalfMillimetre / trials, trials, c.successTre, 100.0 * rate,
              regtest::Quantile(tre, 0.5), regtest::Quantile(tre, 0.95), regtest::Quantile(tre, 1.0),
              static_cast<double>(iterations) / trials);
  EXPECT_GE(rate, c.successRate);
}

INSTANTIATE_TEST_SUITE_P(
  SharedData, IcpRealMesh,
  ::testing::Values(RealMeshCase{ "KidneyPointToPlane", "sksvtk_kidney/kidney.vtk", 1.0, IcpMethod::PointToPlane, 0.5, 0.95 },
                    RealMeshCase{ "KidneyPointToSurface", "sksvtk_kidney/kidney.vtk", 1.0, IcpMethod::PointToSurface, 0.5, 0.95 },
                    RealMeshCase{ "KidneyPointToPointVertices", "sksvtk_kidney/kidney.vtk", 1.0, IcpMethod::PointToPoint, 3.0, 0.95 },
                    RealMeshCase{ "BunnyPointToPlane", "stanford_bunny/stanford-bunny.obj", 1000.0, IcpMethod::PointToPlane, 0.5, 0.95 },
                    RealMeshCase{ "BunnyPointToSurface", "stanford_bunny/stanford-bunny.obj", 1000.0, IcpMethod::PointToSurface, 0.5, 0.95 },
                    RealMeshCase{ "BunnyPointToPointVertices", "stanford_bunny/stanford-bunny.obj", 1000.0, IcpMethod::PointToPoint, 1.0, 0.95 }),
  [](const ::testing::TestParamInfo<RealMeshCase>& info) { return info.param.name; });

TEST(IcpSharedData, MeshesHaveTheExpectedSize)
{
  REGISTRATION_REQUIRE_SHARED_DATA(kidneyPath, "sksvtk_kidney/kidney.vtk");
  REGISTRATION_REQUIRE_SHARED_DATA(bunnyPath, "stanford_bunny/stanford-bunny.obj");
  const Surface kidney = regtest::LoadSurface(kidneyPath);
  EXPECT_EQ(kidney.points.size(), 8905u);
  const Surface bunny = regtest::LoadSurface(bunnyPath);
  EXPECT_EQ(bunny.points.size(), 35947u);
  EXPECT_EQ(bunny.triangles.size(), 69451u);
  for (const Surface* s : { &kidney, &bunny })
  {
    Eigen::Vector3d low = s->points[0], high = s->points[0];
    for (const auto& p : s->points)
    {
      low = low.cwiseMin(p);
      high = high.cwiseMax(p);
    }
    std::printf("[ DATA     ] %zu points, %zu triangles, bounds (%.4f %.4f %.4f) - (%.4f %.4f %.4f)\n", s->points.size(),
                s->triangles.size(), low.x(), low.y(), low.z(), high.x(), high.y(), high.z());
  }
}

TEST(RegistrationTypes, DensifySurfaceStaysOnTheMeshAndFillsIt)
{
  const Surface blob = BumpyBlob(12, 20);
  const Surface dense = DensifySurface(blob, 1.0);
  ASSERT_EQ(dense.points.size(), dense.normals.size());
  EXPECT_GT(dense.points.size(), 10 * blob.points.size());
  const TriangleLocator onMesh(blob.points, blob.triangles);
  for (size_t i = 0; i < dense.points.size(); i += 7)
    EXPECT_LT(onMesh.Closest(dense.points[i]).squaredDistance, 1e-18) << "point " << i;
  // Every point of the surface is within one spacing of a densified point.
  const PointLocator near(dense.points);
  std::mt19937_64 random(4);
  for (const auto& p : regtest::SampleSurface(blob, 2000, 0.0, random, [](const Eigen::Vector3d&) { return true; }))
    EXPECT_LT(std::sqrt(near.Nearest(p).squaredDistance), 1.0);
  EXPECT_THROW(DensifySurface(blob, 0.0), std::invalid_argument);
  EXPECT_THROW(DensifySurface(Surface{ blob.points, {}, {} }, 1.0), std::invalid_argument);
}

TEST(RegistrationTypes, NormalsOfAPlaneAndTheVtkConversion)
{
  Points plane;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      plane.push_back(Eigen::Vector3d(i * 3.0, j * 2.0, 5.0));
  for (const auto& n : EstimateNormals(plane, 8))
    EXPECT_NEAR(std::abs(n.z()), 1.0, 1e-12);
  const Points square = { { 0, 0, 0 }, { 10, 0, 0 }, { 10, 10, 0 }, { 0, 10, 0 } };
  const Points normals = ComputeVertexNormals(square, { { 0, 1, 2 }, { 0, 2, 3 } });
  for (const auto& n : normals)
    EXPECT_LT((n - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
  EXPECT_THROW(ComputeVertexNormals(square, { { 0, 1, 7 } }), std::invalid_argument);

  // A tetrahedron wound inwards (and again outwards): the outward normals
  // point away from its centroid either way, and the centroid comes back.
  const Points tetra = { { 0, 0, 0 }, { 10, 0, 0 }, { 0, 10, 0 }, { 0, 0, 10 } };
  const std::vector<std::array<int, 3>> inward = { { 0, 1, 2 }, { 0, 3, 1 }, { 0, 2, 3 }, { 1, 3, 2 } };
  const std::vector<std::array<int, 3>> outward = [&] {
    std::vector<std::array<int, 3>> flipped = inward;
    for (auto& t : flipped)
      std::swap(t[1], t[2]);
    return flipped;
  }();
  for (const auto* winding : { &inward, &outward })
  {
    Eigen::Vector3d centroid;
    const Points n = ComputeOutwardVertexNormals(tetra, *winding, &centroid);
    EXPECT_LT((centroid - Eigen::Vector3d(2.5, 2.5, 2.5)).norm(), 1e-12);
    for (size_t i = 0; i < tetra.size(); ++i)
      EXPECT_GT(n[i].dot(tetra[i] - centroid), 0.0) << "vertex " << i;
  }
  EXPECT_LT(ComputeVertexNormals(tetra, inward)[1].dot(tetra[1] - Eigen::Vector3d(2.5, 2.5, 2.5)), 0.0);

  // A quad and a strip of four points become two triangles each, all facing +z.
  vtkNew<vtkPolyData> polyData;
  vtkNew<vtkPoints> points;
  for (const auto& p : square)
    points->InsertNextPoint(p.data());
  for (const auto& p : square)
    points->InsertNextPoint(p.x(), p.y(), 20.0);
  polyData->SetPoints(points);
  vtkNew<vtkCellArray> polys;
  const vtkIdType quad[4] = { 0, 1, 2, 3 };
  polys->InsertNextCell(4, quad);
  polyData->SetPolys(polys);
  vtkNew<vtkCellArray> strips;
  const vtkIdType strip[4] = { 4, 5, 7, 6 };
  strips->InsertNextCell(4, strip);
  polyData->SetStrips(strips);
  const Surface surface = SurfaceFromPolyData(polyData);
  ASSERT_EQ(surface.points.size(), 8u);
  ASSERT_EQ(surface.triangles.size(), 4u);
  for (const auto& t : surface.triangles)
  {
    const Eigen::Vector3d n = (surface.points[t[1]] - surface.points[t[0]]).cross(surface.points[t[2]] - surface.points[t[0]]);
    EXPECT_GT(n.z(), 0.0) << t[0] << " " << t[1] << " " << t[2];
  }
  EXPECT_THROW(SurfaceFromPolyData(nullptr), std::invalid_argument);
}
