#include "PoseInterpolation.h"
#include "TrackingTestUtilities.h"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <cmath>

using namespace lapnav::tracking;

namespace
{
constexpr double Pi = 3.14159265358979323846;

ToolPose Pose(double time, double angleDegrees, const Eigen::Vector3d& axis, const Eigen::Vector3d& translation,
  bool valid = true)
{
  ToolPose pose;
  pose.Name = "StylusToTracker";
  pose.Timestamp = time;
  pose.Valid = valid;
  pose.Matrix.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angleDegrees * Pi / 180, axis.normalized()).toRotationMatrix();
  pose.Matrix.topRightCorner<3, 1>() = translation;
  return pose;
}
} // namespace

TEST(PoseInterpolation, LinearTranslationAndSlerpRotation)
{
  const Eigen::Vector3d z(0, 0, 1);
  const ToolPose a = Pose(2.0, 0, z, Eigen::Vector3d(0, 0, 0));
  const ToolPose b = Pose(3.0, 90, z, Eigen::Vector3d(10, -4, 8));
  struct Case
  {
    double Time;
    double Angle;
    double Fraction;
  };
  // Slerp turns at constant angular speed about the common axis: angle = 90 * fraction.
  for (const Case c : { Case{ 2.0, 0, 0 }, Case{ 2.25, 22.5, 0.25 }, Case{ 2.5, 45, 0.5 }, Case{ 3.0, 90, 1 },
         Case{ 1.0, 0, 0 }, Case{ 4.0, 90, 1 } })
  {
    const ToolPose p = InterpolatePose(a, b, c.Time);
    const ToolPose expected = Pose(c.Time, c.Angle, z, c.Fraction * Eigen::Vector3d(10, -4, 8));
    EXPECT_TRUE(p.Matrix.isApprox(expected.Matrix, 1e-12)) << "t = " << c.Time << "\n" << p.Matrix;
    EXPECT_EQ(p.Timestamp, c.Time);
    EXPECT_TRUE(p.Valid);
  }
}

TEST(PoseInterpolation, SlerpTakesTheShorterArc)
{
  const Eigen::Vector3d x(1, 0, 0);
  // 170 and -170 degrees about x are 20 degrees apart through 180.
  const ToolPose p = InterpolatePose(Pose(0, 170, x, Eigen::Vector3d::Zero()), Pose(1, -170, x, Eigen::Vector3d::Zero()), 0.5);
  EXPECT_TRUE(p.Matrix.isApprox(Pose(0.5, 180, x, Eigen::Vector3d::Zero()).Matrix, 1e-12)) << p.Matrix;
}

TEST(PoseInterpolation, ValidOnlyWhenBothAreAndRefusesNaN)
{
  const Eigen::Vector3d z(0, 0, 1);
  EXPECT_FALSE(InterpolatePose(Pose(0, 0, z, Eigen::Vector3d::Zero()), Pose(1, 0, z, Eigen::Vector3d::Zero(), false), 0.5).Valid);
  ToolPose bad = Pose(1, 0, z, Eigen::Vector3d::Zero());
  bad.Matrix(0, 3) = std::nan("");
  EXPECT_THROW_WITH(InterpolatePose(Pose(0, 0, z, Eigen::Vector3d::Zero()), bad, 0.5), std::invalid_argument, "not finite");
  EXPECT_THROW_WITH(PoseAtTime({}, std::nan("")), std::invalid_argument, "time is not finite");
}

TEST(PoseInterpolation, PoseAtTimeUsesValidNeighboursWithinTheGap)
{
  const Eigen::Vector3d z(0, 0, 1);
  const std::vector<ToolPose> samples = { Pose(0.0, 0, z, Eigen::Vector3d(0, 0, 0)),
    Pose(0.1, 0, z, Eigen::Vector3d(100, 0, 0), false), Pose(0.2, 0, z, Eigen::Vector3d(2, 0, 0)),
    Pose(0.3, 0, z, Eigen::Vector3d(3, 0, 0)), Pose(1.3, 0, z, Eigen::Vector3d(13, 0, 0)) };
  PoseAtTimeOptions options;
  options.MaximumGap = 0.5;
  // The invalid sample at 0.1 is stepped over: 0.15 lies 3/4 of the way from 0 to 0.2.
  auto p = PoseAtTime(samples, 0.15, options);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->Matrix(0, 3), 1.5, 1e-12);
  p = PoseAtTime(samples, 0.25, options);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->Matrix(0, 3), 2.5, 1e-12);
  // 0.3 to 1.3 is a 1 s gap: not bridged.
  EXPECT_FALSE(PoseAtTime(samples, 0.8, options));
  // Outside the samples: nothing, unless within the extrapolation tolerance.
  EXPECT_FALSE(PoseAtTime(samples, -0.01, options));
  EXPECT_FALSE(PoseAtTime(samples, 1.31, options));
  options.ExtrapolationTolerance = 0.02;
  ASSERT_TRUE(PoseAtTime(samples, 1.31, options));
  EXPECT_EQ(PoseAtTime(samples, 1.31, options)->Matrix(0, 3), 13.0);
  EXPECT_EQ(PoseAtTime(samples, -0.01, options)->Matrix(0, 3), 0.0);
  // Exactly on a sample.
  EXPECT_NEAR(PoseAtTime(samples, 0.3, options)->Matrix(0, 3), 3.0, 1e-12);
}

TEST(PoseInterpolation, SynchronizeStreamsPairsNearestWithinTolerance)
{
  const std::vector<double> video = { 0.0, 0.1, 0.2, 0.5, 0.6 };
  const std::vector<double> tracking = { 0.005, 0.09, 0.13, 0.215, 0.3, 0.6 };
  const SynchronizationResult result = SynchronizeStreams(video, tracking, 0.020);
  ASSERT_EQ(result.Matches.size(), 4u);
  EXPECT_EQ(result.UnmatchedA, 1u); // 0.5: nearest is 0.6 or 0.3, both > 20 ms
  const std::vector<std::pair<std::size_t, std::size_t>> expected = { { 0, 0 }, { 1, 1 }, { 2, 3 }, { 4, 5 } };
  for (std::size_t k = 0; k < expected.size(); ++k)
  {
    EXPECT_EQ(result.Matches[k].IndexA, expected[k].first);
    EXPECT_EQ(result.Matches[k].IndexB, expected[k].second);
  }
  EXPECT_NEAR(result.Matches[1].Difference, -0.01, 1e-12);
  EXPECT_NEAR(result.MaximumDifference, 0.015, 1e-12);
  EXPECT_EQ(SynchronizeStreams(video, {}, 0.02).UnmatchedA, video.size());
}

TEST(PoseInterpolation, SynchronizeStreamsRefusesBadInput)
{
  EXPECT_THROW_WITH(SynchronizeStreams({ 0.0, 0.2, 0.1 }, { 0.0 }), std::invalid_argument, "stream A: time 2 (0.100000) is before time 1");
  EXPECT_THROW_WITH(SynchronizeStreams({ 0.0 }, { 0.0, std::nan("") }), std::invalid_argument, "stream B: time 1 is not finite");
  EXPECT_THROW_WITH(SynchronizeStreams({ 0.0 }, { 0.0 }, -0.01), std::invalid_argument, "negative");
}
