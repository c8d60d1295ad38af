#include "Statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace lapnav
{
namespace metrics
{
namespace
{
void RequireValues(const std::vector<double>& values, const char* what)
{
  if (values.empty())
  {
    throw std::invalid_argument(std::string(what) + ": no values");
  }
  for (std::size_t i = 0; i < values.size(); ++i)
  {
    if (!std::isfinite(values[i]))
    {
      std::ostringstream message;
      message << what << ": value " << i << " is not finite (" << values[i] << ")";
      throw std::invalid_argument(message.str());
    }
  }
}

std::vector<double> PairedDifferences(const std::vector<double>& a, const std::vector<double>& b, const char* what)
{
  if (a.size() != b.size())
  {
    std::ostringstream message;
    message << what << ": the two samples differ in length (" << a.size() << " and " << b.size()
            << "); paired tests need one value of each per subject";
    throw std::invalid_argument(message.str());
  }
  RequireValues(a, what);
  RequireValues(b, what);
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i)
  {
    d[i] = a[i] - b[i];
  }
  return d;
}

double SampleStandardDeviation(const std::vector<double>& values, double mean)
{
  if (values.size() < 2)
  {
    return 0.0;
  }
  double sum = 0.0;
  for (double v : values)
  {
    sum += (v - mean) * (v - mean);
  }
  return std::sqrt(sum / static_cast<double>(values.size() - 1));
}

// Continued fraction of the incomplete beta function (modified Lentz),
// Numerical Recipes 3rd ed., 6.4.
double BetaContinuedFraction(double a, double b, double x)
{
  const double tiny = 1e-300;
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0;
  double d = 1.0 - qab * x / qap;
  d = std::abs(d) < tiny ? tiny : d;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 10000; ++m)
  {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    d = std::abs(d) < tiny ? tiny : d;
    c = 1.0 + aa / c;
    c = std::abs(c) < tiny ? tiny : c;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    d = std::abs(d) < tiny ? tiny : d;
    c = 1.0 + aa / c;
    c = std::abs(c) < tiny ? tiny : c;
    d = 1.0 / d;
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1.0) < 1e-15)
    {
      break;
    }
  }
  return h;
}

// Regularised incomplete beta I_x(a, b).
double RegularisedIncompleteBeta(double a, double b, double x)
{
  if (x <= 0.0)
  {
    return 0.0;
  }
  if (x >= 1.0)
  {
    return 1.0;
  }
  const double logFront = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(logFront);
  // The continued fraction converges fast below the mean; use the symmetry above it.
  if (x < (a + 1.0) / (a + b + 2.0))
  {
    return front * BetaContinuedFraction(a, b, x) / a;
  }
  return 1.0 - front * BetaContinuedFraction(b, a, 1.0 - x) / b;
}

double TailProbability(double cdfAtStatistic, double survivalAtStatistic, Alternative alternative)
{
  switch (alternative)
  {
    case Alternative::Greater:
      return survivalAtStatistic;
    case Alternative::Less:
      return cdfAtStatistic;
    case Alternative::TwoSided:
    default:
      return std::min(1.0, 2.0 * std::min(cdfAtStatistic, survivalAtStatistic));
  }
}
} // namespace

double Mean(const std::vector<double>& values)
{
  RequireValues(values, "mean");
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

double Percentile(std::vector<double> values, double p)
{
  RequireValues(values, "percentile");
  if (!(p >= 0.0 && p <= 100.0))
  {
    throw std::invalid_argument("percentile: p = " + std::to_string(p) + " is outside [0, 100]");
  }
  std::sort(values.begin(), values.end());
  const double position = p / 100.0 * static_cast<double>(values.size() - 1);
  const std::size_t below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, values.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return values[below] + fraction * (values[above] - values[below]);
}

double Median(const std::vector<double>& values)
{
  return Percentile(values, 50.0);
}

double RootMeanSquare(const std::vector<double>& values)
{
  RequireValues(values, "root mean square");
  double sum = 0.0;
  for (double v : values)
  {
    sum += v * v;
  }
  return std::sqrt(sum / static_cast<double>(values.size()));
}

Summary Summarize(const std::vector<double>& values)
{
  RequireValues(values, "summary");
  Summary s;
  s.Count = values.size();
  s.Mean = Mean(values);
  s.StandardDeviation = SampleStandardDeviation(values, s.Mean);
  s.Median = Percentile(values, 50.0);
  s.Percentile25 = Percentile(values, 25.0);
  s.Percentile75 = Percentile(values, 75.0);
  const auto minmax = std::minmax_element(values.begin(), values.end());
  s.Minimum = *minmax.first;
  s.Maximum = *minmax.second;
  return s;
}

double NormalCdf(double z)
{
  return 0.5 * std::erfc(-z / std::sqrt(2.0));
}

double StudentTCdf(double t, double dof)
{
  if (!(dof > 0.0) || std::isnan(t))
  {
    throw std::invalid_argument("Student t distribution: degrees of freedom must be positive and t a number");
  }
  if (std::isinf(t))
  {
    return t > 0 ? 1.0 : 0.0;
  }
  // P(|T| > |t|) = I_{dof/(dof+t^2)}(dof/2, 1/2) (Abramowitz & Stegun 26.7.1).
  const double tail = 0.5 * RegularisedIncompleteBeta(0.5 * dof, 0.5, dof / (dof + t * t));
  return t > 0 ? 1.0 - tail : tail;
}

double StudentTQuantile(double probability, double dof)
{
  if (!(probability > 0.0 && probability < 1.0))
  {
    throw std::invalid_argument("Student t quantile: probability must be in (0, 1)");
  }
  if (!(dof > 0.0))
  {
    throw std::invalid_argument("Student t quantile: degrees of freedom must be positive");
  }
  // The CDF is monotone: bracket, then bisect to double precision.
  double lo = -1.0, hi = 1.0;
  while (StudentTCdf(lo, dof) > probability)
  {
    lo *= 2.0;
  }
  while (StudentTCdf(hi, dof) < probability)
  {
    hi *= 2.0;
  }
  for (int i = 0; i < 200 && hi - lo > 1e-14 * std::max(1.0, std::abs(hi)); ++i)
  {
    const double mid = 0.5 * (lo + hi);
    (StudentTCdf(mid, dof) < probability ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TestResult PairedTTest(const std::vector<double>& a, const std::vector<double>& b, Alternative alternative)
{
  const std::vector<double> d = PairedDifferences(a, b, "paired t-test");
  if (d.size() < 2)
  {
    throw std::invalid_argument("paired t-test: needs at least 2 pairs, got " + std::to_string(d.size()));
  }
  const double mean = Mean(d);
  const double sd = SampleStandardDeviation(d, mean);
  if (!(sd > 0.0))
  {
    throw std::invalid_argument(
      "paired t-test: all paired differences are equal (zero variance), the t statistic is undefined");
  }
  TestResult result;
  result.Name = "paired t-test";
  result.N = d.size();
  result.DegreesOfFreedom = static_cast<double>(d.size() - 1);
  result.Statistic = mean / (sd / std::sqrt(static_cast<double>(d.size())));
  const double cdf = StudentTCdf(result.Statistic, result.DegreesOfFreedom);
  const double survival = StudentTCdf(-result.Statistic, result.DegreesOfFreedom);
  result.PValue = TailProbability(cdf, survival, alternative);
  return result;
}

TestResult WilcoxonSignedRank(const std::vector<double>& a, const std::vector<double>& b, Alternative alternative)
{
  std::vector<double> d = PairedDifferences(a, b, "Wilcoxon signed-rank test");
  d.erase(std::remove(d.begin(), d.end(), 0.0), d.end());
  if (d.empty())
  {
    throw std::invalid_argument("Wilcoxon signed-rank test: every paired difference is zero");
  }
  const std::size_t n = d.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return std::abs(d[i]) < std::abs(d[j]); });

  // Mid-ranks for ties; the tie sizes enter the variance correction.
  std::vector<double> rank(n);
  double tieCorrection = 0.0;
  bool ties = false;
  for (std::size_t start = 0; start < n;)
  {
    std::size_t end = start + 1;
    while (end < n && std::abs(d[order[end]]) == std::abs(d[order[start]]))
    {
      ++end;
    }
    const double midRank = 0.5 * static_cast<double>(start + 1 + end);
    for (std::size_t k = start; k < end; ++k)
    {
      rank[order[k]] = midRank;
    }
    const double t = static_cast<double>(end - start);
    if (end - start > 1)
    {
      ties = true;
      tieCorrection += t * t * t - t;
    }
    start = end;
  }
  double wPlus = 0.0;
  for (std::size_t i = 0; i < n; ++i)
  {
    if (d[i] > 0)
    {
      wPlus += rank[i];
    }
  }

  TestResult result;
  result.Name = "Wilcoxon signed-rank test";
  result.Statistic = wPlus;
  result.N = n;
  const double nd = static_cast<double>(n);
  if (n < 50 && !ties)
  {
    // Exact null distribution: the number of subsets of {1..n} with each rank sum.
    const std::size_t maxSum = n * (n + 1) / 2;
    std::vector<double> count(maxSum + 1, 0.0);
    count[0] = 1.0;
    for (std::size_t r = 1; r <= n; ++r)
    {
      for (std::size_t s = maxSum; s >= r; --s)
      {
        count[s] += count[s - r];
      }
    }
    const double total = std::ldexp(1.0, static_cast<int>(n));
    const std::size_t w = static_cast<std::size_t>(std::llround(wPlus));
    double atMost = 0.0;
    for (std::size_t s = 0; s <= w; ++s)
    {
      atMost += count[s];
    }
    const double atLeast = total - atMost + count[w];
    result.Exact = true;
    result.PValue = TailProbability(atMost / total, atLeast / total, alternative);
    return result;
  }
  // Normal approximation with tie and continuity corrections (as R's wilcox.test).
  const double centre = wPlus - nd * (nd + 1.0) / 4.0;
  const double sigma = std::sqrt(nd * (nd + 1.0) * (2.0 * nd + 1.0) / 24.0 - tieCorrection / 48.0);
  if (!(sigma > 0.0))
  {
    throw std::invalid_argument("Wilcoxon signed-rank test: zero variance of the statistic");
  }
  double correction = 0.5;
  if (alternative == Alternative::TwoSided)
  {
    correction = centre > 0 ? 0.5 : (centre < 0 ? -0.5 : 0.0);
  }
  else if (alternative == Alternative::Less)
  {
    correction = -0.5;
  }
  const double z = (centre - correction) / sigma;
  result.PValue = TailProbability(NormalCdf(z), NormalCdf(-z), alternative);
  return result;
}

Interval MeanDifferenceInterval(const std::vector<double>& a, const std::vector<double>& b, double level)
{
  if (!(level > 0.0 && level < 1.0))
  {
    throw std::invalid_argument("confidence interval: level must be in (0, 1), got " + std::to_string(level));
  }
  const std::vector<double> d = PairedDifferences(a, b, "confidence interval");
  if (d.size() < 2)
  {
    throw std::invalid_argument("confidence interval: needs at least 2 pairs, got " + std::to_string(d.size()));
  }
  Interval interval;
  interval.Level = level;
  interval.Estimate = Mean(d);
  const double n = static_cast<double>(d.size());
  const double halfWidth =
    StudentTQuantile(0.5 + 0.5 * level, n - 1.0) * SampleStandardDeviation(d, interval.Estimate) / std::sqrt(n);
  interval.Lower = interval.Estimate - halfWidth;
  interval.Upper = interval.Estimate + halfWidth;
  return interval;
}
} // namespace metrics
} // namespace lapnav
