// The study simulator against its own noise models: with a noise source
// switched off its recordings are exact, with it on they have the stated
// statistics; the simulated source plays back exactly what was queued.
#include "ClosestPointLocators.h"
#include "RegistrationTestData.h"
#include "Random.h"
#include "SimulatedToolSource.h"
#include "StudySimulation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace sim = lapnav::simulation;
namespace reg = lapnav::registration;

namespace
{
// A closed UV ellipsoid with outward triangles, a kidney-sized stand-in (semi-axes in mm).
reg::Surface Ellipsoid(double a = 30.0, double b = 25.0, double c = 55.0, int rings = 40, int segments = 60)
{
  return regtest::UvSurface(rings, segments, [&](double theta, double phi) {
    return Eigen::Vector3d(a * std::sin(theta) * std::cos(phi), b * std::sin(theta) * std::sin(phi), c * std::cos(theta));
  });
}

sim::SessionOptions Noiseless()
{
  sim::SessionOptions o;
  o.Noise.PointerFle = 0.0;
  o.Noise.LandmarkIdentification = 0.0;
  o.Noise.BendingBias = 0.0;
  o.Noise.SlipProbability = 0.0;
  o.SurfacePoints = 220;
  return o;
}

double DistanceToSurface(const reg::TriangleLocator& locator, const Eigen::Matrix4d& modelToTracker,
  const Eigen::Vector3d& trackerPoint)
{
  Eigen::Vector3d p = reg::TransformPoint(modelToTracker.inverse(), trackerPoint);
  return std::sqrt(locator.Closest(p).squaredDistance);
}
} // namespace

TEST(Random, SameSeedSameSequenceAndStandardNormalMoments)
{
  sim::Random a(42);
  sim::Random b(42);
  for (int i = 0; i < 100; ++i)
  {
    ASSERT_EQ(a.Normal(), b.Normal());
  }
  sim::Random r(7);
  const int n = 200000;
  double sum = 0.0;
  double squares = 0.0;
  for (int i = 0; i < n; ++i)
  {
    double x = r.Normal();
    sum += x;
    squares += x * x;
  }
  // Standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032 for the variance.
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(squares / n, 1.0, 0.015);
}

TEST(SpacedSamples, KeepsOnePointPerSpacingOfTravel)
{
  reg::Points tips;
  for (int i = 0; i <= 20; ++i)
  {
    tips.push_back({ 0.5 * i, 0.0, 0.0 }); // 0 .. 10 mm in 0.5 mm steps
  }
  std::vector<int> kept = sim::SpacedSamples(tips, 2.0);
  EXPECT_EQ(kept, (std::vector<int>{ 0, 4, 8, 12, 16, 20 }));
  EXPECT_TRUE(sim::SpacedSamples({}, 2.0).empty());
}

TEST(StudySimulation, WithoutNoiseEveryRecordingIsExact)
{
  const reg::Surface model = Ellipsoid();
  const reg::Points planned = sim::CharacteristicLandmarks(model);
  ASSERT_EQ(planned.size(), 4u);
  // The poles of the ellipsoid are its extremes along z.
  EXPECT_NEAR(planned[0].z(), 55.0, 1e-9);
  EXPECT_NEAR(planned[1].z(), -55.0, 1e-9);
  sim::SessionOptions options = Noiseless();
  options.Seed = 3;
  const sim::Session s = sim::SimulateSession(model, planned, options);
  ASSERT_EQ(s.Landmarks.size(), planned.size());
  for (size_t i = 0; i < planned.size(); ++i)
  {
    EXPECT_LT((s.Landmarks[i].Tip - reg::TransformPoint(s.ModelToTracker, planned[i])).norm(), 1e-9);
  }
  ASSERT_EQ(s.Fiducials.size(), 4u);
  reg::TriangleLocator locator(model.points, model.triangles);
  for (size_t i = 0; i < s.Fiducials.size(); ++i)
  {
    EXPECT_LT((s.FiducialRecordings[i].Tip - reg::TransformPoint(s.ModelToTracker, s.Fiducials[i])).norm(), 1e-9);
    EXPECT_LT((s.FiducialReacquisitions[i].Tip - reg::TransformPoint(s.ModelToTrackerSecondary, s.Fiducials[i])).norm(),
      1e-9);
    // Marker tops are 1 mm above the surface.
    EXPECT_NEAR(std::sqrt(locator.Closest(s.Fiducials[i]).squaredDistance), 1.0, 0.05);
  }
  EXPECT_EQ(s.OffSurfaceSamples, 0);
  int kept = 0;
  for (const auto& stroke : s.Strokes)
  {
    reg::Points tips;
    for (const auto& sample : stroke)
    {
      EXPECT_LT(DistanceToSurface(locator, s.ModelToTracker, sample.Tip), 1e-6);
      tips.push_back(sample.Tip);
    }
    kept += static_cast<int>(sim::SpacedSamples(tips, 2.0).size());
  }
  EXPECT_GE(kept, options.SurfacePoints);
  // Time runs forward through the session.
  EXPECT_LT(s.Landmarks.back().Timestamp, s.Strokes.front().front().Timestamp);
  EXPECT_LT(s.Strokes.back().back().Timestamp, s.FiducialRecordings.front().Timestamp);
  EXPECT_GE(s.FiducialReacquisitions.front().Timestamp, s.SecondaryStart);
  // The organ moved by at most 10 degrees between the two registrations.
  Eigen::Matrix3d motion = s.ModelToTrackerSecondary.topLeftCorner<3, 3>() * s.ModelToTracker.topLeftCorner<3, 3>().transpose();
  EXPECT_LE(Eigen::AngleAxisd(motion).angle() * 180.0 / 3.14159265358979323846, 10.0 + 1e-9);
}

TEST(StudySimulation, PointerNoiseHasTheStatedStandardDeviation)
{
  const reg::Surface model = Ellipsoid();
  const reg::Points planned = sim::CharacteristicLandmarks(model);
  sim::SessionOptions options = Noiseless();
  options.Noise.PointerFle = 0.8;
  options.SurfacePoints = 5;
  double squares = 0.0;
  int count = 0;
  for (int seed = 1; seed <= 300; ++seed)
  {
    options.Seed = seed;
    sim::Session s = sim::SimulateSession(model, planned, options);
    for (size_t i = 0; i < s.Fiducials.size(); ++i)
    {
      squares += (s.FiducialRecordings[i].Tip - reg::TransformPoint(s.ModelToTracker, s.Fiducials[i])).squaredNorm();
      squares +=
        (s.FiducialReacquisitions[i].Tip - reg::TransformPoint(s.ModelToTrackerSecondary, s.Fiducials[i])).squaredNorm();
      count += 6; // two recordings, three axes each
    }
  }
  // 7200 squared normals: the per-axis SD is within 3 % of sigma.
  EXPECT_NEAR(std::sqrt(squares / count), 0.8, 0.8 * 0.03);
}

TEST(StudySimulation, SlippedPointsAreRecordedAboveTheSurface)
{
  const reg::Surface model = Ellipsoid();
  sim::SessionOptions options = Noiseless();
  options.Noise.SlipProbability = 0.2;
  options.Noise.SlipHeight = 4.0;
  options.Seed = 11;
  sim::Session s = sim::SimulateSession(model, sim::CharacteristicLandmarks(model), options);
  ASSERT_GT(s.OffSurfaceSamples, 0);
  reg::TriangleLocator locator(model.points, model.triangles);
  for (const auto& stroke : s.Strokes)
  {
    for (const auto& sample : stroke)
    {
      double d = DistanceToSurface(locator, s.ModelToTracker, sample.Tip);
      if (sample.OffSurface)
      {
        // Height in [2, 6] mm above a convex surface: the distance can only be smaller by curvature.
        EXPECT_GT(d, 1.5);
        EXPECT_LT(d, 6.0 + 1e-6);
      }
      else
      {
        EXPECT_LT(d, 1e-6);
      }
    }
  }
}

TEST(StudySimulation, RefusesBadInput)
{
  const reg::Surface model = Ellipsoid();
  const reg::Points planned = sim::CharacteristicLandmarks(model);
  struct Case
  {
    const char* Name;
    std::function<void(sim::SessionOptions&, reg::Surface&, reg::Points&)> Spoil;
    const char* Phrase;
  };
  const Case cases[] = {
    { "negative FLE", [](auto& o, auto&, auto&) { o.Noise.PointerFle = -1.0; }, "PointerFle" },
    { "NaN FLE", [](auto& o, auto&, auto&) { o.Noise.PointerFle = std::nan(""); }, "PointerFle" },
    { "two fiducials", [](auto& o, auto&, auto&) { o.FiducialCount = 2; }, "FiducialCount" },
    { "absurd point count", [](auto& o, auto&, auto&) { o.SurfacePoints = 1 << 30; }, "SurfacePoints" },
    { "slip probability", [](auto& o, auto&, auto&) { o.Noise.SlipProbability = 2.0; }, "SlipProbability" },
    { "no triangles", [](auto&, auto& m, auto&) { m.triangles.clear(); }, "no triangles" },
    { "empty model", [](auto&, auto& m, auto&) { m = reg::Surface(); }, "points" },
    { "two landmarks", [](auto&, auto&, auto& l) { l.resize(2); }, "at least 3 planned landmarks" },
    { "NaN landmark", [](auto&, auto&, auto& l) { l[0].x() = std::nan(""); }, "NaN" },
  };
  for (const Case& c : cases)
  {
    SCOPED_TRACE(c.Name);
    sim::SessionOptions o;
    reg::Surface m = model;
    reg::Points l = planned;
    c.Spoil(o, m, l);
    try
    {
      sim::SimulateSession(m, l, o);
      ADD_FAILURE() << "no exception";
    }
    catch (const std::invalid_argument& e)
    {
      EXPECT_NE(std::string(e.what()).find(c.Phrase), std::string::npos) << e.what();
    }
  }
}

TEST(SimulatedToolSource, PlaysBackWhatWasQueued)
{
  sim::SimulatedToolSource source;
  EXPECT_TRUE(source.IsConnected());
  EXPECT_FALSE(source.LatestPose("StylusTipToTracker"));
  EXPECT_TRUE(source.TransformNames().empty());
  source.Queue({ { Eigen::Vector3d(1, 2, 3), 0.5, false }, { Eigen::Vector3d(4, 5, 6), 0.75, true } });
  EXPECT_EQ(source.Remaining(), 2u);
  ASSERT_TRUE(source.Advance());
  auto pose = source.LatestPose("StylusTipToTracker");
  ASSERT_TRUE(pose);
  EXPECT_TRUE(pose->Valid);
  EXPECT_EQ((pose->Matrix.topRightCorner<3, 1>()), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(pose->Timestamp, 0.5);
  EXPECT_FALSE(source.LatestPose("StylusToTracker"));
  ASSERT_TRUE(source.Advance());
  EXPECT_EQ((source.LatestPose("StylusTipToTracker")->Matrix.topRightCorner<3, 1>()), Eigen::Vector3d(4, 5, 6));
  EXPECT_FALSE(source.Advance());
  EXPECT_EQ(source.TransformNames(), std::vector<std::string>{ "StylusTipToTracker" });
}

TEST(StudySimulation, APostResectionPushMovesTheMarkersTheTraceAndTheTruth)
{
  const reg::Surface surface = Ellipsoid();
  const reg::Points planned = sim::CharacteristicLandmarks(surface);
  sim::SessionOptions rigid = Noiseless();
  rigid.Seed = 6;
  sim::SessionOptions pushed = rigid;
  pushed.Deformation.Amplitude = 8.0;
  pushed.Deformation.Sigma = 25.0;
  pushed.Deformation.TracePoints = 300;
  const sim::Session a = sim::SimulateSession(surface, planned, rigid);
  const sim::Session b = sim::SimulateSession(surface, planned, pushed);
  // Everything before the resection, and the rigid motion, are the same draws.
  ASSERT_EQ(a.Strokes.size(), b.Strokes.size());
  EXPECT_EQ(a.ModelToTrackerSecondary, b.ModelToTrackerSecondary);
  EXPECT_EQ(a.FiducialRecordings.back().Tip, b.FiducialRecordings.back().Tip);
  EXPECT_TRUE(a.PostResectionTrace.empty());
  EXPECT_EQ(sim::DeformedModelPoint(a, surface.points[3]), surface.points[3]);
  // The push: Amplitude at its centre, tilted 45 degrees from the inward normal.
  EXPECT_NEAR(b.DeformationDisplacement.norm(), 8.0, 1e-12);
  EXPECT_NEAR((sim::DeformedModelPoint(b, b.DeformationCentre) - b.DeformationCentre).norm(), 8.0, 1e-12);
  // The markers (noiseless) sit where the truth puts the deformed marker tops.
  const reg::Points truth = sim::TrueSecondaryPositions(b, b.Fiducials);
  double moved = 0.0;
  for (size_t i = 0; i < b.Fiducials.size(); ++i)
  {
    EXPECT_LT((b.FiducialReacquisitions[i].Tip - truth[i]).norm(), 1e-9);
    moved = std::max(moved, (b.FiducialReacquisitions[i].Tip - a.FiducialReacquisitions[i].Tip).norm());
  }
  // A 20 mm ring in a 25 mm push: exp(-(16..24)^2 / 1250) of 8 mm, 5.2 to 6.6 mm.
  EXPECT_GT(moved, 4.0);
  EXPECT_LT(moved, 8.0);
  // The noiseless trace lies on the deformed surface (vertices moved; the
  // flat triangles between them bend by less than 0.2 mm here).
  ASSERT_EQ(b.PostResectionTrace.size(), 300u);
  reg::Points deformedVertices;
  for (const Eigen::Vector3d& p : surface.points)
  {
    deformedVertices.push_back(sim::DeformedModelPoint(b, p));
  }
  const reg::TriangleLocator deformed(deformedVertices, surface.triangles);
  for (const auto& s : b.PostResectionTrace)
  {
    EXPECT_LT(DistanceToSurface(deformed, b.ModelToTrackerSecondary, s.Tip), 0.2);
    EXPECT_GT(s.Timestamp, b.FiducialReacquisitions.back().Timestamp);
  }
  EXPECT_GT(b.RefinementStart, b.FiducialReacquisitions.back().Timestamp);
}

TEST(StudySimulation, RefusesABadDeformation)
{
  const reg::Surface surface = Ellipsoid();
  const reg::Points planned = sim::CharacteristicLandmarks(surface);
  const struct
  {
    double Amplitude, Sigma;
    int Trace;
    const char* Phrase;
  } cases[] = { { 50.0, 25.0, 0, "a larger push folds the organ" }, { -1.0, 25.0, 0, "Deformation.Amplitude" },
    { 5.0, 0.0, 0, "Deformation.Sigma" }, { 5.0, std::nan(""), 0, "Deformation.Sigma" },
    { 5.0, 25.0, -3, "Deformation.TracePoints" } };
  for (const auto& c : cases)
  {
    SCOPED_TRACE(c.Phrase);
    sim::SessionOptions o;
    o.Deformation.Amplitude = c.Amplitude;
    o.Deformation.Sigma = c.Sigma;
    o.Deformation.TracePoints = c.Trace;
    try
    {
      sim::SimulateSession(surface, planned, o);
      ADD_FAILURE() << "accepted";
    }
    catch (const std::invalid_argument& e)
    {
      EXPECT_NE(std::string(e.what()).find(c.Phrase), std::string::npos) << e.what();
    }
  }
}
