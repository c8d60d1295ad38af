// Pivot calibration against synthetic ground truth: a known tip offset and
// pivot point, poses rotating about the pivot; exact recovery without noise,
// a noise sweep, RANSAC against outliers, and every refusal.
#include "PivotCalibration.h"

#include "CalibrationTestUtilities.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

namespace cal = lapnav::calibration;
using calibtest::AxisAngle;
using calibtest::Rigid;

namespace
{
const Eigen::Vector3d TrueTip(108.5, 7.8, -2.5);
const Eigen::Vector3d TruePivot(-40.0, 120.0, 35.0);

// Tool poses whose tip sits on the pivot: R random within a cone of
// `maxDegrees`, translation chosen so that R tip + p = pivot, plus noise on
// the translation (tracker position noise, mm).
std::vector<Eigen::Matrix4d> PivotPoses(int n, double maxDegrees, double noise, unsigned seed)
{
  std::mt19937 random(seed);
  std::vector<Eigen::Matrix4d> poses;
  for (int i = 0; i < n; ++i)
  {
    const Eigen::Matrix3d r = calibtest::RandomRotation(random, maxDegrees) * AxisAngle(30.0, { 0, 0, 1 });
    Eigen::Vector3d p = TruePivot - r * TrueTip;
    if (noise > 0.0)
    {
      p += calibtest::RandomVector(random, noise);
    }
    poses.push_back(Rigid(r, p));
  }
  return poses;
}
} // namespace

TEST(PivotCalibration, RecoversTipAndPivotExactlyWithoutNoise)
{
  for (cal::PivotMethod method : { cal::PivotMethod::LeastSquares, cal::PivotMethod::Ransac })
  {
    cal::PivotOptions options;
    options.Method = method;
    const cal::PivotResult r = cal::CalibratePivot(PivotPoses(50, 40.0, 0.0, 1), options);
    EXPECT_LT((r.TipOffset - TrueTip).norm(), 1e-6) << cal::PivotMethodToString(method);
    EXPECT_LT((r.PivotPoint - TruePivot).norm(), 1e-6) << cal::PivotMethodToString(method);
    EXPECT_LT(r.RmsDistance, 1e-6);
    EXPECT_EQ(r.InlierCount, 50u);
    EXPECT_GT(r.RotationRangeDegrees, 15.0);
  }
}

TEST(PivotCalibration, RmsDefinitionsDifferBySqrtThree)
{
  const cal::PivotResult r = cal::CalibratePivot(PivotPoses(100, 40.0, 0.5, 2));
  double sum = 0.0;
  for (double d : r.Distances)
  {
    sum += d * d;
  }
  EXPECT_NEAR(r.RmsDistance, std::sqrt(sum / 100.0), 1e-12);
  EXPECT_NEAR(r.RmsPerCoordinate * std::sqrt(3.0), r.RmsDistance, 1e-12);
  EXPECT_GE(r.MaximumDistance, r.RmsDistance);
}

// The noise sweep: tip error grows with the tracker noise; for isotropic noise
// sigma per coordinate the RMS 3D distance approaches sigma sqrt(3 (n-2)/n).
TEST(PivotCalibration, NoiseSweep)
{
  std::printf("  noise sigma (mm) | tip error lsq (mm) | tip error ransac (mm) | RMS 3D (mm) | RMS per coord (mm)\n");
  for (double sigma : { 0.0, 0.1, 0.25, 0.5, 1.0 })
  {
    const auto poses = PivotPoses(400, 45.0, sigma, 3);
    const cal::PivotResult lsq = cal::CalibratePivot(poses);
    cal::PivotOptions options;
    options.Method = cal::PivotMethod::Ransac;
    options.RansacInlierThreshold = std::max(1.0, 4.0 * sigma);
    const cal::PivotResult ransac = cal::CalibratePivot(poses, options);
    const double tipError = (lsq.TipOffset - TrueTip).norm();
    std::printf("  %16.2f | %18.2e | %21.2e | %11.4f | %18.4f\n", sigma, tipError,
      (ransac.TipOffset - TrueTip).norm(), lsq.RmsDistance, lsq.RmsPerCoordinate);
    if (sigma == 0.0)
    {
      EXPECT_LT(tipError, 1e-6);
    }
    else
    {
      // Residual of a 6-parameter fit to 3n noisy coordinates.
      EXPECT_NEAR(lsq.RmsPerCoordinate, sigma * std::sqrt((3.0 * 400 - 6) / (3.0 * 400)), 0.1 * sigma);
      EXPECT_LT(tipError, 2.0 * sigma);
    }
  }
}

TEST(PivotCalibration, RansacRejectsOutliersThatSpoilLeastSquares)
{
  auto poses = PivotPoses(200, 40.0, 0.1, 4);
  std::mt19937 random(5);
  // A quarter of the poses were recorded after the tip slipped: 5-20 mm away.
  for (int i = 0; i < 50; ++i)
  {
    poses[static_cast<std::size_t>(i * 4)].topRightCorner<3, 1>() += calibtest::RandomVector(random, 10.0);
  }
  const cal::PivotResult lsq = cal::CalibratePivot(poses);
  cal::PivotOptions options;
  options.Method = cal::PivotMethod::Ransac;
  options.RansacInlierThreshold = 1.0;
  const cal::PivotResult ransac = cal::CalibratePivot(poses, options);
  EXPECT_LT((ransac.TipOffset - TrueTip).norm(), 0.2);
  EXPECT_LT(5.0 * (ransac.TipOffset - TrueTip).norm(), (lsq.TipOffset - TrueTip).norm());
  EXPECT_GE(ransac.InlierCount, 150u);
  EXPECT_LE(ransac.InlierCount, 160u);
  for (int i = 0; i < 50; ++i)
  {
    EXPECT_FALSE(ransac.Inliers[static_cast<std::size_t>(i * 4)] && ransac.Distances[static_cast<std::size_t>(i * 4)] > 1.0);
  }
}

TEST(PivotCalibration, RefusesTooLittleRotation)
{
  // 5 degree cone: at most 10 degrees between two poses.
  try
  {
    cal::CalibratePivot(PivotPoses(50, 5.0, 0.0, 6));
    FAIL() << "expected a refusal";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find("below the 15.000 degrees needed"), std::string::npos) << e.what();
  }
  // The same poses are accepted when the caller lowers the bar.
  cal::PivotOptions lenient;
  lenient.MinimumRotationDegrees = 1.0;
  EXPECT_LT((cal::CalibratePivot(PivotPoses(50, 5.0, 0.0, 6), lenient).TipOffset - TrueTip).norm(), 1e-5);
}

TEST(PivotCalibration, RotationRangeIsTheLargestPairwiseAngle)
{
  std::vector<Eigen::Matrix4d> poses = { Rigid(AxisAngle(0, { 1, 0, 0 }), Eigen::Vector3d::Zero()),
    Rigid(AxisAngle(10, { 1, 0, 0 }), Eigen::Vector3d::Zero()), Rigid(AxisAngle(-12, { 1, 0, 0 }), Eigen::Vector3d::Zero()),
    Rigid(AxisAngle(7, { 0, 1, 0 }), Eigen::Vector3d::Zero()) };
  EXPECT_NEAR(cal::RotationRangeDegrees(poses), 22.0, 1e-9);
}

struct BadPoseCase
{
  const char* Name;
  int Count;
  int Corrupt; // 0 none, 1 NaN, 2 scaled, 3 bottom row
  const char* Phrase;
};

class PivotBadInput : public ::testing::TestWithParam<BadPoseCase>
{
};

TEST_P(PivotBadInput, IsRefusedWithMessage)
{
  const BadPoseCase& c = GetParam();
  auto poses = PivotPoses(c.Count, 40.0, 0.0, 7);
  if (c.Corrupt == 1)
  {
    poses[1](0, 3) = std::nan("");
  }
  else if (c.Corrupt == 2)
  {
    poses[1].topLeftCorner<3, 3>() *= 1.1;
  }
  else if (c.Corrupt == 3)
  {
    poses[1](3, 0) = 0.5;
  }
  try
  {
    cal::CalibratePivot(poses);
    FAIL() << c.Name;
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find(c.Phrase), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, PivotBadInput,
  ::testing::Values(BadPoseCase{ "two poses", 2, 0, "at least 3 poses, got 2" },
    BadPoseCase{ "no poses", 0, 0, "at least 3 poses, got 0" }, BadPoseCase{ "NaN", 10, 1, "pose 1 has a NaN" },
    BadPoseCase{ "scaled", 10, 2, "pose 1 is not rigid" }, BadPoseCase{ "bottom row", 10, 3, "0 0 0 1" }));

TEST(PivotCalibration, MethodNames)
{
  EXPECT_EQ(cal::PivotMethodFromString("ransac"), cal::PivotMethod::Ransac);
  EXPECT_EQ(cal::PivotMethodFromString("lsq"), cal::PivotMethod::LeastSquares);
  EXPECT_THROW(cal::PivotMethodFromString("svd"), std::invalid_argument);
}

TEST(PivotCalibration, RansacWithoutConsensusFails)
{
  // Poses of two different pivots, half each, with a tight threshold and a
  // required inlier fraction of 90 %.
  auto poses = PivotPoses(40, 40.0, 0.0, 8);
  for (std::size_t i = 0; i < 20; ++i)
  {
    poses[i].topRightCorner<3, 1>() += Eigen::Vector3d(30, 0, 0);
  }
  cal::PivotOptions options;
  options.Method = cal::PivotMethod::Ransac;
  options.RansacMinimumInlierFraction = 0.9;
  try
  {
    cal::CalibratePivot(poses, options);
    FAIL();
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("no consensus"), std::string::npos) << e.what();
  }
}

// Several divots touched in turn, with transit poses between them: one tip,
// every divot recovered.
TEST(PivotCalibration, MultiplePivotsShareOneTip)
{
  const std::vector<Eigen::Vector3d> divots = { { 0, 0, 0 }, { 140, 0, 20 }, { 140, 50, 0 }, { -30, 60, 10 } };
  std::mt19937 random(9);
  std::vector<Eigen::Matrix4d> poses;
  for (std::size_t k = 0; k < divots.size(); ++k)
  {
    for (int i = 0; i < 60; ++i)
    {
      const Eigen::Matrix3d r = calibtest::RandomRotation(random, 30.0);
      poses.push_back(Rigid(r, divots[k] - r * TrueTip + calibtest::RandomVector(random, 0.05)));
    }
    for (int i = 0; i < 20; ++i) // moving to the next divot: no common pivot
    {
      poses.push_back(Rigid(calibtest::RandomRotation(random, 30.0), calibtest::RandomVector(random, 80.0)));
    }
  }
  cal::PivotOptions options;
  options.Method = cal::PivotMethod::Ransac;
  const cal::MultiplePivotResult r = cal::CalibrateMultiplePivots(poses, 4, options);
  EXPECT_LT((r.TipOffset - TrueTip).norm(), 0.1);
  ASSERT_EQ(r.PivotPoints.size(), 4u);
  for (const Eigen::Vector3d& d : divots)
  {
    double nearest = 1e9;
    for (const Eigen::Vector3d& p : r.PivotPoints)
    {
      nearest = std::min(nearest, (p - d).norm());
    }
    EXPECT_LT(nearest, 0.1);
  }
  for (std::size_t count : r.PosesPerPivot)
  {
    EXPECT_GE(count, 58u);
    EXPECT_LE(count, 62u);
  }
  EXPECT_NEAR(r.RmsPerCoordinate, 0.05, 0.02);
  try
  {
    cal::CalibrateMultiplePivots(poses, 5, options);
    FAIL();
  }
  catch (const std::runtime_error& e)
  {
    EXPECT_NE(std::string(e.what()).find("found 4 of the 5 pivots"), std::string::npos) << e.what();
  }
}
