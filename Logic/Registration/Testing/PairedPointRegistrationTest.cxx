// Paired-point registration, leave-one-out analysis and the Fitzpatrick
// FRE/TRE predictions against synthetic ground truth and Monte-Carlo runs.
#include "FiducialErrors.h"
#include "PairedPointRegistration.h"
#include "RegistrationTestData.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>

#include <cmath>
#include <random>

using namespace lapnav::registration;

namespace
{
Points RandomPoints(std::mt19937_64& random, size_t count, const Eigen::Vector3d& extent)
{
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  Points points;
  for (size_t i = 0; i < count; ++i)
    points.push_back(Eigen::Vector3d(uniform(random) * extent.x(), uniform(random) * extent.y(), uniform(random) * extent.z()));
  return points;
}

Eigen::Matrix4d RandomRigid(std::mt19937_64& random)
{
  std::uniform_real_distribution<double> angle(0.0, 180.0);
  std::uniform_real_distribution<double> shift(-200.0, 200.0);
  Eigen::Matrix4d t = regtest::RandomPose(random, angle(random), 0.0, Eigen::Vector3d::Zero());
  t.topRightCorner<3, 1>() = Eigen::Vector3d(shift(random), shift(random), shift(random));
  return t;
}

// A realistic fiducial layout on a kidney: both poles, the hilum, the lateral border (mm).
Points KidneyFiducials()
{
  return { { 0, 0, 55 }, { 5, 0, -55 }, { -25, 5, 0 }, { 30, -10, 5 } };
}
} // namespace

struct RecoveryCase
{
  unsigned seed;
  size_t count;
};

class PairedPointRecovery : public ::testing::TestWithParam<RecoveryCase>
{
};

TEST_P(PairedPointRecovery, RecoversRandomRigidTransformExactly)
{
  std::mt19937_64 random(GetParam().seed);
  const Points moving = RandomPoints(random, GetParam().count, Eigen::Vector3d(120, 80, 60));
  const Eigen::Matrix4d truth = RandomRigid(random);
  const Points fixed = TransformPoints(truth, moving);
  const PairedPointResult result = RegisterPairedPoints(fixed, moving);
  EXPECT_LT((result.transform - truth).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR((result.transform.topLeftCorner<3, 3>().determinant()), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(result.scale, 1.0);
  EXPECT_LT(result.fre, 1e-9);
  ASSERT_EQ(result.residualLengths.size(), moving.size());
  for (double r : result.residualLengths)
    EXPECT_LT(r, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Seeds, PairedPointRecovery,
                         ::testing::Values(RecoveryCase{ 1, 3 }, RecoveryCase{ 2, 3 }, RecoveryCase{ 3, 4 }, RecoveryCase{ 4, 4 },
                                           RecoveryCase{ 5, 7 }, RecoveryCase{ 6, 10 }, RecoveryCase{ 7, 20 },
                                           RecoveryCase{ 8, 20 }, RecoveryCase{ 9, 1000 }, RecoveryCase{ 10, 5 }));

TEST(PairedPointRegistration, MirroredSetGivesTheBestRotationNotTheReflection)
{
  std::mt19937_64 random(42);
  const Points moving = RandomPoints(random, 6, Eigen::Vector3d(100, 80, 60));
  Points fixed;
  for (const auto& p : moving)
    fixed.push_back(Eigen::Vector3d(p.x(), p.y(), -p.z()));
  // Plain Arun: R = U V^T of the cross-covariance. Confirm it reflects here.
  Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mm = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < moving.size(); ++i)
  {
    mf += fixed[i];
    mm += moving[i];
  }
  mf /= 6.0;
  mm /= 6.0;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < moving.size(); ++i)
    h += (fixed[i] - mf) * (moving[i] - mm).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  ASSERT_LT((svd.matrixU() * svd.matrixV().transpose()).determinant(), 0.0) << "the test case must make plain Arun reflect";

  const PairedPointResult result = RegisterPairedPoints(fixed, moving);
  const Eigen::Matrix3d r = result.transform.topLeftCorner<3, 3>();
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  // No rotation does better: compare with many random ones, each with its best translation.
  for (int k = 0; k < 2000; ++k)
  {
    const Eigen::Matrix3d q = Eigen::AngleAxisd(std::uniform_real_distribution<double>(0, M_PI)(random), regtest::RandomDirection(random)).toRotationMatrix();
    double sum = 0.0;
    for (size_t i = 0; i < moving.size(); ++i)
      sum += (fixed[i] - mf - q * (moving[i] - mm)).squaredNorm();
    ASSERT_GE(std::sqrt(sum / 6.0), result.fre - 1e-9);
  }
}

TEST(PairedPointRegistration, CoplanarNoisyPointsAreNotReflectedThroughTheirPlane)
{
  // Four coplanar fiducials with noise: plain Arun returns the reflection through
  // the plane for some noise draws. Find such a draw, then check our answer.
  int found = 0;
  for (unsigned seed = 1; seed < 400 && found < 3; ++seed)
  {
    std::mt19937_64 random(seed);
    Points moving = RandomPoints(random, 4, Eigen::Vector3d(80, 60, 0));
    const Eigen::Matrix4d truth = RandomRigid(random);
    std::normal_distribution<double> noise(0.0, 2.0);
    Points fixed = TransformPoints(truth, moving);
    for (auto& p : fixed)
      p += Eigen::Vector3d(noise(random), noise(random), noise(random));
    Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mm = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < 4; ++i)
    {
      mf += fixed[i] / 4.0;
      mm += moving[i] / 4.0;
    }
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < 4; ++i)
      h += (fixed[i] - mf) * (moving[i] - mm).transpose();
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d plain = svd.matrixU() * svd.matrixV().transpose();
    if (plain.determinant() > 0.0)
      continue;
    ++found;
    const PairedPointResult result = RegisterPairedPoints(fixed, moving);
    const Eigen::Matrix3d r = result.transform.topLeftCorner<3, 3>();
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    const double angleError = Eigen::AngleAxisd(r * truth.topLeftCorner<3, 3>().transpose()).angle() * 180.0 / M_PI;
    EXPECT_LT(angleError, 10.0) << "seed " << seed;
    // A target 50 mm off the plane: the reflection would put it about 100 mm off.
    const Eigen::Vector3d target(0, 0, 50);
    const Eigen::Vector3d truthTarget = TransformPoint(truth, target);
    EXPECT_LT((TransformPoint(result.transform, target) - truthTarget).norm(), 15.0);
    EXPECT_GT((plain * (target - mm) + mf - truthTarget).norm(), 80.0);
  }
  EXPECT_EQ(found, 3) << "expected noise draws that make plain Arun reflect";
}

class PairedPointSimilarity : public ::testing::TestWithParam<double>
{
};

TEST_P(PairedPointSimilarity, RecoversScale)
{
  std::mt19937_64 random(7);
  const Points moving = RandomPoints(random, 8, Eigen::Vector3d(100, 70, 50));
  Eigen::Matrix4d truth = RandomRigid(random);
  truth.topLeftCorner<3, 3>() *= GetParam();
  const Points fixed = TransformPoints(truth, moving);
  PairedPointOptions options;
  options.similarity = true;
  const PairedPointResult result = RegisterPairedPoints(fixed, moving, options);
  EXPECT_NEAR(result.scale, GetParam(), 1e-9 * GetParam());
  EXPECT_LT((result.transform - truth).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, GetParam()));
  EXPECT_LT(result.fre, 1e-9 * std::max(1.0, GetParam()));
  // Rigid registration of the same pairs cannot absorb the scale.
  if (std::abs(GetParam() - 1.0) > 1e-3)
  {
    EXPECT_GT(RegisterPairedPoints(fixed, moving).fre, 0.1);
  }
}

INSTANTIATE_TEST_SUITE_P(Scales, PairedPointSimilarity, ::testing::Values(0.25, 0.9, 1.0, 1.1, 3.0, 1000.0));

TEST(PairedPointRegistration, ZeroWeightRemovesAPairFromTheFit)
{
  std::mt19937_64 random(11);
  Points moving = RandomPoints(random, 6, Eigen::Vector3d(100, 80, 60));
  const Eigen::Matrix4d truth = RandomRigid(random);
  Points fixed = TransformPoints(truth, moving);
  fixed[2] += Eigen::Vector3d(8, -3, 5); // mis-picked
  PairedPointOptions options;
  options.weights = { 1, 1, 0, 1, 1, 1 };
  const PairedPointResult weighted = RegisterPairedPoints(fixed, moving, options);
  EXPECT_LT((weighted.transform - truth).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(weighted.fre, 1e-9) << "FRE is weighted: the excluded pair does not count";
  EXPECT_NEAR(weighted.residualLengths[2], Eigen::Vector3d(8, -3, 5).norm(), 1e-9);
  const PairedPointResult plain = RegisterPairedPoints(fixed, moving);
  EXPECT_GT((plain.transform - truth).cwiseAbs().maxCoeff(), 0.1);
}

TEST(PairedPointRegistration, WeightsPullTheFitTowardsHeavyPairs)
{
  std::mt19937_64 random(12);
  const Points moving = RandomPoints(random, 5, Eigen::Vector3d(100, 80, 60));
  Points fixed = TransformPoints(RandomRigid(random), moving);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (auto& p : fixed)
    p += Eigen::Vector3d(noise(random), noise(random), noise(random));
  const PairedPointResult unit = RegisterPairedPoints(fixed, moving);
  PairedPointOptions same;
  same.weights.assign(5, 3.5);
  EXPECT_LT((RegisterPairedPoints(fixed, moving, same).transform - unit.transform).cwiseAbs().maxCoeff(), 1e-12)
    << "uniform weights must not change the answer";
  double previous = unit.residualLengths[0];
  for (double w : { 2.0, 10.0, 100.0, 1e4 })
  {
    PairedPointOptions options;
    options.weights = { w, 1, 1, 1, 1 };
    const PairedPointResult result = RegisterPairedPoints(fixed, moving, options);
    EXPECT_LT(result.residualLengths[0], previous) << "weight " << w;
    previous = result.residualLengths[0];
  }
  EXPECT_LT(previous, 0.01 * unit.residualLengths[0]);
}

TEST(PairedPointRegistration, AcceptsRealisticKidneyLayoutAndPlanarFiducials)
{
  const Points moving = KidneyFiducials();
  std::mt19937_64 random(3);
  const Eigen::Matrix4d truth = RandomRigid(random);
  EXPECT_LT((RegisterPairedPoints(TransformPoints(truth, moving), moving).transform - truth).cwiseAbs().maxCoeff(), 1e-9);
  const Points triangle = { { 0, 0, 0 }, { 100, 0, 0 }, { 50, 2, 0 } }; // 2 mm off the line: accepted
  EXPECT_NO_THROW(RegisterPairedPoints(TransformPoints(truth, triangle), triangle));
}

struct RefusalCase
{
  std::string name;
  Points fixed;
  Points moving;
  std::vector<double> weights;
  std::string phrase;
};

class PairedPointRefusal : public ::testing::TestWithParam<RefusalCase>
{
};

TEST_P(PairedPointRefusal, RefusesWithMessage)
{
  const RefusalCase& c = GetParam();
  PairedPointOptions options;
  options.weights = c.weights;
  try
  {
    RegisterPairedPoints(c.fixed, c.moving, options);
    FAIL() << c.name << ": accepted";
  }
  catch (const std::invalid_argument& e)
  {
    EXPECT_NE(std::string(e.what()).find(c.phrase), std::string::npos) << c.name << ": " << e.what();
  }
}

namespace
{
const double NaN = std::numeric_limits<double>::quiet_NaN();
const double Inf = std::numeric_limits<double>::infinity();
const Points Four = KidneyFiducials();
const Points Collinear = { { 0, 0, 0 }, { 50, 0, 0 }, { 100, 0, 0 } };
const Points NearlyCollinear = { { 0, 0, 0 }, { 50, 0.3, 0 }, { 100, 0, 0 }, { 75, 0, 0.2 } };
} // namespace

INSTANTIATE_TEST_SUITE_P(
  Degenerate, PairedPointRefusal,
  ::testing::Values(
    RefusalCase{ "two pairs", { { 0, 0, 0 }, { 1, 0, 0 } }, { { 0, 0, 0 }, { 1, 0, 0 } }, {}, "fewer than three" },
    RefusalCase{ "none", {}, {}, {}, "fewer than three" },
    RefusalCase{ "counts differ", Four, { Four[0], Four[1], Four[2] }, {}, "counts differ" },
    RefusalCase{ "NaN moving", Four, { Four[0], Four[1], Four[2], { NaN, 0, 0 } }, {}, "NaN or infinite" },
    RefusalCase{ "inf fixed", { Four[0], { 0, Inf, 0 }, Four[2], Four[3] }, Four, {}, "NaN or infinite" },
    RefusalCase{ "duplicate moving", Four, { Four[0], Four[1], Four[0], Four[3] }, {}, "duplicate" },
    RefusalCase{ "duplicate fixed", { Four[0], Four[1], Four[2], Four[2] }, Four, {}, "duplicate" },
    RefusalCase{ "three collinear", Collinear, Collinear, {}, "collinear" },
    RefusalCase{ "nearly collinear", NearlyCollinear, NearlyCollinear, {}, "collinear" },
    RefusalCase{ "collinear fixed only", { Collinear[0], Collinear[1], Collinear[2], { 25, 0, 0 } }, Four, {}, "fixed points are (nearly) collinear" },
    RefusalCase{ "negative weight", Four, Four, { 1, -1, 1, 1 }, "weight 1 is negative" },
    RefusalCase{ "NaN weight", Four, Four, { 1, 1, NaN, 1 }, "weight 2" },
    RefusalCase{ "weight count", Four, Four, { 1, 1, 1 }, "3 weights for 4" },
    RefusalCase{ "two positive weights", Four, Four, { 1, 1, 0, 0 }, "positive weight" }),
  [](const ::testing::TestParamInfo<RefusalCase>& info) {
    std::string name = info.param.name;
    for (char& ch : name)
      if (!std::isalnum(static_cast<unsigned char>(ch)))
        ch = '_';
    return name;
  });

class LeaveOneOutDisplaced : public ::testing::TestWithParam<int>
{
};

TEST_P(LeaveOneOutDisplaced, FlagsTheDisplacedFiducial)
{
  const int displaced = GetParam();
  std::mt19937_64 random(100 + displaced);
  const Points moving = { { 0, 0, 55 }, { 5, 0, -55 }, { -25, 5, 0 }, { 30, -10, 5 }, { 10, 25, 20 }, { -5, -20, -25 } };
  const Eigen::Matrix4d truth = RandomRigid(random);
  Points fixed = TransformPoints(truth, moving);
  std::normal_distribution<double> noise(0.0, 0.25);
  for (auto& p : fixed)
    p += Eigen::Vector3d(noise(random), noise(random), noise(random));
  const LeaveOneOutResult clean = LeaveOneOut(fixed, moving);
  EXPECT_EQ(clean.suspect, -1) << "no fiducial moved yet";
  for (size_t i = 0; i < moving.size(); ++i)
    EXPECT_LT(clean.errors[i], 3.0 * clean.expectedErrors[i]) << "fiducial " << i;
  fixed[displaced] += 6.0 * regtest::RandomDirection(random);
  const LeaveOneOutResult result = LeaveOneOut(fixed, moving);
  ASSERT_EQ(result.errors.size(), moving.size());
  EXPECT_EQ(result.suspect, displaced);
  EXPECT_GT(result.errors[displaced], 3.0 * result.expectedErrors[displaced]);
  EXPECT_GT(result.errors[displaced], 4.0);
  // Without the displaced pair the others agree to within the noise.
  EXPECT_LT(result.freWithout[displaced], 1.0);
}

INSTANTIATE_TEST_SUITE_P(EachFiducial, LeaveOneOutDisplaced, ::testing::Range(0, 6));

TEST(LeaveOneOut, RefusesFewerThanFourAndMarksIndispensablePairs)
{
  const Points three = { { 0, 0, 0 }, { 100, 0, 0 }, { 0, 60, 0 } };
  EXPECT_THROW(LeaveOneOut(three, three), std::invalid_argument);
  // Without pair 3 the other three are collinear: its error cannot be measured.
  const Points four = { { 0, 0, 0 }, { 50, 0, 0 }, { 100, 0, 0 }, { 50, 40, 10 } };
  const LeaveOneOutResult result = LeaveOneOut(four, four);
  EXPECT_TRUE(std::isnan(result.errors[3]));
  EXPECT_NEAR(result.errors[0], 0.0, 1e-9);
  EXPECT_EQ(result.suspect, -1);
}

TEST(FiducialErrors, ClosedFormValues)
{
  EXPECT_DOUBLE_EQ(ExpectedFreSquared(4, 2.0), 0.5 * 4.0);
  EXPECT_DOUBLE_EQ(ExpectedFreSquared(10, 1.0), 0.8);
  EXPECT_NEAR(EstimateFleFromFre(4, std::sqrt(0.5)), 1.0, 1e-12);
  // Four fiducials at the corners of a 2a x 2b rectangle (a=40, b=20):
  // f_1^2 = b^2 (x axis), f_2^2 = a^2 (y axis), f_3^2 = a^2 + b^2 (z axis).
  const Points rectangle = { { 40, 20, 0 }, { -40, 20, 0 }, { -40, -20, 0 }, { 40, -20, 0 } };
  EXPECT_NEAR(ExpectedTreSquared(rectangle, Eigen::Vector3d::Zero(), 1.0), 0.25, 1e-12) << "at the centroid TRE^2 = FLE^2/N";
  const Eigen::Vector3d target(0, 0, 30); // d_1 = d_2 = 30, d_3 = 0
  const double expected = 1.0 / 4.0 * (1.0 + (900.0 / 400.0 + 900.0 / 1600.0) / 3.0);
  EXPECT_NEAR(ExpectedTreSquared(rectangle, target, 1.0), expected, 1e-12);
  EXPECT_THROW(ExpectedTreSquared(Collinear, target, 1.0), std::invalid_argument);
}

struct MonteCarloCase
{
  size_t fiducials;
  unsigned seed;
};

class FitzpatrickMonteCarlo : public ::testing::TestWithParam<MonteCarloCase>
{
};

// FLE isotropic with sigma per axis on the fixed fiducials only: FLE^2 = 3 sigma^2.
TEST_P(FitzpatrickMonteCarlo, MeanTreAndFreMatchPredictions)
{
  const size_t n = GetParam().fiducials;
  std::mt19937_64 random(GetParam().seed);
  const Points moving = RandomPoints(random, n, Eigen::Vector3d(120, 80, 60));
  const Eigen::Matrix4d truth = RandomRigid(random);
  const Points fixedTrue = TransformPoints(truth, moving);
  const Points targets = { { 0, 0, 0 }, { 60, 40, 30 }, { -80, 10, 50 }, { 20, -70, -40 } };
  const double sigma = 0.5;
  const double fle = std::sqrt(3.0) * sigma;
  const int trials = 20000;
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> treSquared(targets.size(), 0.0);
  double freSquared = 0.0;
  Points fixed(n);
  for (int trial = 0; trial < trials; ++trial)
  {
    for (size_t i = 0; i < n; ++i)
      fixed[i] = fixedTrue[i] + Eigen::Vector3d(noise(random), noise(random), noise(random));
    const PairedPointResult result = RegisterPairedPoints(fixed, moving);
    freSquared += result.fre * result.fre;
    for (size_t k = 0; k < targets.size(); ++k)
      treSquared[k] += (TransformPoint(result.transform, targets[k]) - TransformPoint(truth, targets[k])).squaredNorm();
  }
  const double predictedFre = ExpectedFreSquared(n, fle);
  const double measuredFre = freSquared / trials;
  EXPECT_NEAR(measuredFre / predictedFre, 1.0, 0.05) << "N=" << n;
  for (size_t k = 0; k < targets.size(); ++k)
  {
    const double predicted = ExpectedTreSquared(moving, targets[k], fle);
    const double measured = treSquared[k] / trials;
    EXPECT_NEAR(measured / predicted, 1.0, 0.10) << "N=" << n << " target " << k;
    std::printf("[ MC       ] N=%2zu target %zu: mean TRE^2 %.4f predicted %.4f (ratio %.3f)\n", n, k, measured, predicted,
                measured / predicted);
  }
  std::printf("[ MC       ] N=%2zu mean FRE^2 %.4f predicted %.4f (ratio %.3f)\n", n, measuredFre, predictedFre,
              measuredFre / predictedFre);
}

INSTANTIATE_TEST_SUITE_P(FiducialCounts, FitzpatrickMonteCarlo,
                         ::testing::Values(MonteCarloCase{ 4, 2024 }, MonteCarloCase{ 10, 2025 }, MonteCarloCase{ 20, 2026 }));
