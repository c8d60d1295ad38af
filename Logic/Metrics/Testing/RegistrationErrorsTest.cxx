#include "RegistrationErrors.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace lapnav::metrics;

namespace
{
Eigen::Matrix4d Rigid(double angleZ, const Eigen::Vector3d& t)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angleZ, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m.topRightCorner<3, 1>() = t;
  return m;
}
} // namespace

TEST(RegistrationErrors, TargetErrorsOfATranslationAndARotation)
{
  const Points targets = { { 0, 0, 0 }, { 10, 0, 0 }, { 0, 0, 5 } };
  // A pure 2 mm translation error moves every target by 2 mm.
  const auto shifted = TargetRegistrationErrors(Rigid(0, { 2, 0, 0 }), Eigen::Matrix4d::Identity(), targets);
  for (double e : shifted)
  {
    EXPECT_NEAR(e, 2.0, 1e-12);
  }
  // A rotation about z by a: a target at radius r moves by the chord 2 r sin(a/2).
  const double a = 0.1;
  const auto rotated = TargetRegistrationErrors(Rigid(a, { 0, 0, 0 }), Eigen::Matrix4d::Identity(), targets);
  EXPECT_NEAR(rotated[0], 0.0, 1e-12);
  EXPECT_NEAR(rotated[1], 2 * 10 * std::sin(a / 2), 1e-12);
  EXPECT_NEAR(rotated[2], 0.0, 1e-12);
}

TEST(RegistrationErrors, FiducialErrorIsTheRmsOfResiduals)
{
  const Points moving = { { 0, 0, 0 }, { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1 } };
  Points fixed = moving;
  fixed[0] += Eigen::Vector3d(3, 0, 0); // residuals 3, 0, 0, 4
  fixed[3] += Eigen::Vector3d(0, 4, 0);
  EXPECT_NEAR(FiducialRegistrationError(Eigen::Matrix4d::Identity(), moving, fixed), std::sqrt(25.0 / 4.0), 1e-12);
  const Eigen::Matrix4d t = Rigid(0.3, { 1, 2, 3 });
  Points mapped;
  for (const auto& p : moving)
  {
    mapped.push_back(t.topLeftCorner<3, 3>() * p + t.topRightCorner<3, 1>());
  }
  EXPECT_NEAR(FiducialRegistrationError(t, moving, mapped), 0.0, 1e-12);
}

TEST(RegistrationErrors, RelativeReductionAndStorageError)
{
  EXPECT_DOUBLE_EQ(RelativeRmseReduction(2.0, 0.5), 0.75);
  EXPECT_DOUBLE_EQ(RelativeRmseReduction(2.0, 3.0), -0.5);
  const auto increase = FiducialStorageErrors({ 1.0, 2.0 }, { 3.5, 1.5 });
  ASSERT_EQ(increase.size(), 2u);
  EXPECT_DOUBLE_EQ(increase[0], 2.5);
  EXPECT_DOUBLE_EQ(increase[1], -0.5);
  const auto d = PointDistances({ { 0, 0, 0 } }, { { 3, 4, 12 } });
  EXPECT_DOUBLE_EQ(d[0], 13.0);
}

TEST(RegistrationErrors, RefusesBadInput)
{
  auto message = [](auto&& f) -> std::string {
    try
    {
      f();
    }
    catch (const std::invalid_argument& e)
    {
      return e.what();
    }
    return "(no exception)";
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message([] { RelativeRmseReduction(0.0, 0.0); }).find("initial RMSE is 0"), std::string::npos);
  EXPECT_NE(message([] { PointDistances({ { 0, 0, 0 } }, {}); }).find("mismatched counts (1 and 0)"),
    std::string::npos);
  EXPECT_NE(message([&] { TargetRegistrationErrors(Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity(),
                            { { 0, nan, 0 } }); })
              .find("point 0 has a non-finite coordinate"),
    std::string::npos);
  EXPECT_NE(message([] { FiducialRegistrationError(Eigen::Matrix4d::Identity(), {}, {}); }).find("no fiducials"),
    std::string::npos);
  EXPECT_NE(message([] { FiducialStorageErrors({ 1.0 }, { 1.0, 2.0 }); }).find("mismatched counts"), std::string::npos);
}
