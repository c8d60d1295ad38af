// Descriptive statistics and the paired tests the studies report: one-sided or
// two-sided paired t-test, Wilcoxon signed-rank test, and the t-based confidence
// interval of a mean paired difference.
// References: Student's t (Abramowitz & Stegun 26.7, via the regularised
// incomplete beta function, Numerical Recipes 3rd ed. 6.4); Wilcoxon (1945),
// exact null distribution for n < 50 without ties (as R), else the normal
// approximation with tie and continuity corrections (Lehmann, Nonparametrics, 1975).
#ifndef lapnav_metrics_Statistics_h
#define lapnav_metrics_Statistics_h

#include <cstddef>
#include <string>
#include <vector>

namespace lapnav
{
namespace metrics
{
/// The alternative hypothesis about the paired difference d = a - b.
enum class Alternative
{
  TwoSided, ///< mean (median) of d is not 0
  Greater,  ///< mean (median) of d is greater than 0
  Less,     ///< mean (median) of d is less than 0
};

struct Summary
{
  std::size_t Count = 0;
  double Mean = 0.0;
  double StandardDeviation = 0.0; ///< sample SD (n - 1); 0 for a single value
  double Median = 0.0;
  double Percentile25 = 0.0;
  double Percentile75 = 0.0;
  double Minimum = 0.0;
  double Maximum = 0.0;
};

/// Throws std::invalid_argument for an empty list or a non-finite value.
Summary Summarize(const std::vector<double>& values);

/// The p-th percentile (p in [0, 100]) by linear interpolation between order
/// statistics (Hyndman & Fan type 7, as R, NumPy and Excel's PERCENTILE.INC).
double Percentile(std::vector<double> values, double p);

double Mean(const std::vector<double>& values);
double Median(const std::vector<double>& values);
double RootMeanSquare(const std::vector<double>& values);

struct TestResult
{
  std::string Name;           ///< "paired t-test", "Wilcoxon signed-rank test"
  double Statistic = 0.0;     ///< t, or W+ (sum of the ranks of the positive differences)
  double PValue = 1.0;
  std::size_t N = 0;          ///< pairs used (Wilcoxon: non-zero differences)
  double DegreesOfFreedom = 0.0; ///< t-test only
  bool Exact = false;         ///< Wilcoxon: exact null distribution used
};

/// Paired t-test of d = a - b. Throws std::invalid_argument for mismatched
/// lengths, fewer than 2 pairs, non-finite values, or all differences equal
/// (zero variance: the statistic is undefined).
TestResult PairedTTest(const std::vector<double>& a, const std::vector<double>& b,
  Alternative alternative = Alternative::TwoSided);

/// Wilcoxon signed-rank test of d = a - b; zero differences are dropped
/// (Wilcoxon's convention), ties get mid-ranks. Throws std::invalid_argument for
/// mismatched lengths, non-finite values or no non-zero difference.
TestResult WilcoxonSignedRank(const std::vector<double>& a, const std::vector<double>& b,
  Alternative alternative = Alternative::TwoSided);

struct Interval
{
  double Estimate = 0.0; ///< mean of a - b
  double Lower = 0.0;
  double Upper = 0.0;
  double Level = 0.95;
};

/// Two-sided t-based confidence interval of the mean paired difference a - b.
Interval MeanDifferenceInterval(const std::vector<double>& a, const std::vector<double>& b, double level = 0.95);

/// Distribution functions the tests use, exposed for the tests and reports.
double StudentTCdf(double t, double degreesOfFreedom);
double StudentTQuantile(double probability, double degreesOfFreedom);
double NormalCdf(double z);
} // namespace metrics
} // namespace lapnav

#endif
