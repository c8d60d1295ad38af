#include "Statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace lapnav::metrics;

namespace
{
// Hollander & Wolfe (1973, p. 29), the example of R's wilcox.test and t.test
// documentation: depression scale before (x) and after (y) a tranquilliser.
const std::vector<double> HollanderX = { 1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30 };
const std::vector<double> HollanderY = { 0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29 };

template <typename F>
std::string MessageOf(F&& f)
{
  try
  {
    f();
  }
  catch (const std::invalid_argument& e)
  {
    return e.what();
  }
  return "(no exception)";
}
} // namespace

TEST(Statistics, SummaryAndPercentilesFollowTypeSeven)
{
  const Summary s = Summarize({ 4.0, 1.0, 3.0, 2.0 });
  EXPECT_EQ(s.Count, 4u);
  EXPECT_DOUBLE_EQ(s.Mean, 2.5);
  EXPECT_DOUBLE_EQ(s.Median, 2.5);
  EXPECT_DOUBLE_EQ(s.Percentile25, 1.75); // R: quantile(1:4, 0.25)
  EXPECT_DOUBLE_EQ(s.Percentile75, 3.25);
  EXPECT_DOUBLE_EQ(s.Minimum, 1.0);
  EXPECT_DOUBLE_EQ(s.Maximum, 4.0);
  EXPECT_NEAR(s.StandardDeviation, std::sqrt(5.0 / 3.0), 1e-15);
  EXPECT_DOUBLE_EQ(Percentile({ 10, 20, 30, 40, 50 }, 90), 46.0);
  EXPECT_DOUBLE_EQ(Summarize({ 7.0 }).StandardDeviation, 0.0);
  EXPECT_DOUBLE_EQ(RootMeanSquare({ 3.0, 4.0 }), std::sqrt(12.5));
}

TEST(Statistics, DistributionFunctionsMatchTables)
{
  // Two-sided 95 % critical values from any t table.
  struct Case
  {
    double Probability, Dof, Quantile;
  } cases[] = { { 0.975, 10, 2.228139 }, { 0.95, 8, 1.859548 }, { 0.975, 17, 2.109816 }, { 0.995, 3, 5.840909 },
    { 0.975, 1, 12.706205 } };
  for (const Case& c : cases)
  {
    EXPECT_NEAR(StudentTQuantile(c.Probability, c.Dof), c.Quantile, 2e-6) << c.Dof;
    EXPECT_NEAR(StudentTCdf(c.Quantile, c.Dof), c.Probability, 1e-6) << c.Dof;
    EXPECT_NEAR(StudentTCdf(-c.Quantile, c.Dof), 1.0 - c.Probability, 1e-6) << c.Dof;
  }
  // One degree of freedom is the Cauchy distribution: F(t) = 1/2 + atan(t)/pi.
  for (double t : { -3.0, -0.5, 0.0, 0.7, 10.0 })
  {
    EXPECT_NEAR(StudentTCdf(t, 1.0), 0.5 + std::atan(t) / M_PI, 1e-13) << t;
  }
  EXPECT_NEAR(NormalCdf(1.959963985), 0.975, 1e-9);
  EXPECT_NEAR(NormalCdf(0.0), 0.5, 1e-15);
  // Large degrees of freedom approach the normal distribution.
  EXPECT_NEAR(StudentTCdf(1.959963985, 1e7), 0.975, 1e-6);
}

TEST(Statistics, PairedTTestMatchesPublishedExample)
{
  // R: t.test(x, y, paired = TRUE, alternative = "greater"): t = 3.0354, df = 8, p-value = 0.008088.
  const TestResult greater = PairedTTest(HollanderX, HollanderY, Alternative::Greater);
  EXPECT_NEAR(greater.Statistic, 3.0354, 5e-5);
  EXPECT_DOUBLE_EQ(greater.DegreesOfFreedom, 8.0);
  EXPECT_NEAR(greater.PValue, 0.008088, 5e-7);
  EXPECT_EQ(greater.N, 9u);
  const TestResult twoSided = PairedTTest(HollanderX, HollanderY, Alternative::TwoSided);
  EXPECT_NEAR(twoSided.PValue, 2 * 0.008088, 1e-6);
  const TestResult less = PairedTTest(HollanderX, HollanderY, Alternative::Less);
  EXPECT_NEAR(less.PValue, 1.0 - 0.008088, 1e-6);
}

TEST(Statistics, MeanDifferenceIntervalMatchesPublishedExample)
{
  // By hand: mean difference 0.4318889, s = 0.4268555, and the table value
  // t(0.975, 8) = 2.306004 give 0.4318889 -/+ 2.306004 * 0.4268555 / 3 = [0.1037787, 0.7599991].
  const Interval ci = MeanDifferenceInterval(HollanderX, HollanderY, 0.95);
  EXPECT_NEAR(ci.Estimate, 0.4318889, 1e-7);
  EXPECT_NEAR(ci.Lower, 0.1037787, 2e-7);
  EXPECT_NEAR(ci.Upper, 0.7599991, 2e-7);
  const Interval wider = MeanDifferenceInterval(HollanderX, HollanderY, 0.99);
  EXPECT_LT(wider.Lower, ci.Lower);
  EXPECT_GT(wider.Upper, ci.Upper);
}

TEST(Statistics, WilcoxonExactMatchesPublishedExample)
{
  // R: wilcox.test(x, y, paired = TRUE, alternative = "greater"): V = 40, p-value = 0.01953
  // (by hand: W- = 2 + 3, and 10 of the 512 sign patterns have W+ >= 40).
  const TestResult greater = WilcoxonSignedRank(HollanderX, HollanderY, Alternative::Greater);
  EXPECT_TRUE(greater.Exact);
  EXPECT_DOUBLE_EQ(greater.Statistic, 40.0);
  EXPECT_DOUBLE_EQ(greater.PValue, 10.0 / 512.0);
  EXPECT_DOUBLE_EQ(WilcoxonSignedRank(HollanderX, HollanderY).PValue, 20.0 / 512.0);
  // P(W+ <= 40) = 1 - P(W+ >= 41) = 1 - P(W+ <= 4) = 1 - 7/512.
  EXPECT_DOUBLE_EQ(WilcoxonSignedRank(HollanderX, HollanderY, Alternative::Less).PValue, 505.0 / 512.0);
  // Swapping the samples mirrors the statistic: W+ becomes W- = 45 - 40.
  const TestResult swapped = WilcoxonSignedRank(HollanderY, HollanderX, Alternative::Less);
  EXPECT_DOUBLE_EQ(swapped.Statistic, 5.0);
  EXPECT_DOUBLE_EQ(swapped.PValue, 10.0 / 512.0);
}

TEST(Statistics, WilcoxonWithTiesUsesCorrectedNormalApproximation)
{
  // Worked by hand: non-zero differences 1.5 -0.5 2 2 -1 3 0.5 2.5 4 (the zero is
  // dropped); mid-ranks give W+ = 45 - (1.5 + 3) = 40.5; two tie pairs give
  // sigma^2 = 9*10*19/24 - 12/48 = 71; z = (40.5 - 22.5 - 0.5)/sqrt(71) = 2.076868;
  // p = 1 - Phi(z) = 0.0189069.
  const std::vector<double> a = { 1.5, -0.5, 2.0, 2.0, -1.0, 3.0, 0.5, 2.5, 0.0, 4.0 };
  const std::vector<double> zero(a.size(), 0.0);
  const TestResult r = WilcoxonSignedRank(a, zero, Alternative::Greater);
  EXPECT_FALSE(r.Exact);
  EXPECT_EQ(r.N, 9u);
  EXPECT_DOUBLE_EQ(r.Statistic, 40.5);
  EXPECT_NEAR(r.PValue, 0.0189069, 1e-6);
  EXPECT_NEAR(WilcoxonSignedRank(a, zero).PValue, 0.0378138, 2e-6);
}

TEST(Statistics, WilcoxonExactAndApproximateAgreeForLargeSamples)
{
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.6, 1.0);
  std::vector<double> a(49), b(49, 0.0);
  for (double& v : a)
  {
    v = noise(random);
  }
  const TestResult exact = WilcoxonSignedRank(a, b, Alternative::Greater);
  ASSERT_TRUE(exact.Exact);
  a.push_back(noise(random));
  b.push_back(0.0);
  a.push_back(noise(random));
  b.push_back(0.0);
  // Two more pairs barely move the p-value; the normal approximation takes over.
  const TestResult approximate = WilcoxonSignedRank(a, b, Alternative::Greater);
  ASSERT_FALSE(approximate.Exact);
  EXPECT_NEAR(std::log(approximate.PValue), std::log(exact.PValue), 1.0);
  EXPECT_LT(approximate.PValue, 0.05);
}

TEST(Statistics, RefusesBadInputWithClearMessages)
{
  const std::vector<double> three = { 1, 2, 3 }, two = { 1, 2 };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(MessageOf([&] { PairedTTest(three, two); }).find("differ in length"), std::string::npos);
  EXPECT_NE(MessageOf([&] { PairedTTest({ 1.0 }, { 2.0 }); }).find("at least 2 pairs"), std::string::npos);
  EXPECT_NE(MessageOf([&] { PairedTTest({ 1, 2, 3 }, { 0, 1, 2 }); }).find("zero variance"), std::string::npos);
  EXPECT_NE(MessageOf([&] { WilcoxonSignedRank(three, three); }).find("every paired difference is zero"),
    std::string::npos);
  EXPECT_NE(MessageOf([&] { Summarize({ 1.0, nan }); }).find("value 1 is not finite"), std::string::npos);
  EXPECT_NE(MessageOf([&] { Summarize({}); }).find("no values"), std::string::npos);
  EXPECT_NE(MessageOf([&] { Percentile(three, 101); }).find("outside [0, 100]"), std::string::npos);
  EXPECT_NE(MessageOf([&] { MeanDifferenceInterval(three, three, 1.5); }).find("level must be in (0, 1)"),
    std::string::npos);
}
