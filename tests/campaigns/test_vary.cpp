// The distributions of --vary, checked statistically with fixed seeds (issue 17), and the
// campaign's statistics (Wilson interval, percentiles) against values computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include <Eigen/Geometry>

#include "campaigns/campaign.hpp"
#include "campaigns/vary.hpp"

namespace uvs {
namespace {

constexpr int kDraws = 20000;
// Standard error of a mean of kDraws draws is sigma / sqrt(kDraws) = 0.0071 sigma; 5 standard
// errors: a correct sampler fails with probability < 1e-6, a biased one (e.g. [0, 1] instead
// of [-1, 1]) by far more.
constexpr double kMeanTol = 5.0 / 141.42;

VarySpec Spec(const std::string& text) {
  VarySpec s;
  std::string why;
  EXPECT_TRUE(ParseVary(text, &s, &why)) << why;
  return s;
}

KeyValue Number(double v) { return KeyValue{{v}, {}}; }

std::vector<double> Column(const std::string& text, const KeyValue& base, std::uint64_t seed = 7) {
  const std::vector<VarySpec> specs = {Spec(text)};
  std::vector<double> v;
  for (int r = 0; r < kDraws; ++r) v.push_back(DrawRun(specs, {base}, seed, r)[0].column);
  return v;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}
double Sd(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / (v.size() - 1));
}

TEST(Vary, UniformMeanAndLimits) {
  const std::vector<double> v = Column("sim.duration=uniform(2,5)", {});
  for (double x : v) {
    EXPECT_GE(x, 2.0);
    EXPECT_LT(x, 5.0);
  }
  const double sd = 3.0 / std::sqrt(12.0);
  EXPECT_NEAR(Mean(v), 3.5, kMeanTol * sd);
  EXPECT_NEAR(Sd(v), sd, 0.02 * sd);  // sd of a sample sd ~ sd / sqrt(2 n) = 0.5 %: 4 of them
}

TEST(Vary, NormalMeanAndSigma) {
  const std::vector<double> v = Column("noise.pixel_sigma=normal(1,0.25)", {});
  EXPECT_NEAR(Mean(v), 1.0, kMeanTol * 0.25);
  EXPECT_NEAR(Sd(v), 0.25, 0.02 * 0.25);
  int within = 0;  // 68.27 % within one sigma; binomial sd 0.33 %, 5 of them
  for (double x : v) within += std::abs(x - 1.0) < 0.25;
  EXPECT_NEAR(within / double(kDraws), 0.6827, 0.0165);
}

TEST(Vary, RelativeWithinPercentOfTheBase) {
  const std::vector<double> v = Column("estimate.au=relative(20)", Number(800.0));
  for (double x : v) {
    EXPECT_GE(x, 800.0 * 0.8);
    EXPECT_LE(x, 800.0 * 1.2);
  }
  EXPECT_NEAR(Mean(v), 800.0, kMeanTol * 160.0 / std::sqrt(3.0));
  // Both ends reached: the draw spans +-pct, not a part of it.
  EXPECT_LT(*std::min_element(v.begin(), v.end()), 800.0 * 0.801);
  EXPECT_GT(*std::max_element(v.begin(), v.end()), 800.0 * 1.199);
}

TEST(Vary, RotationAngleNeverAboveItsBoundAndAxisUniform) {
  const VarySpec spec = Spec("estimate.R=rotation(15)");
  const Eigen::Matrix3d base = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  KeyValue b{{}, {3, 3}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) b.values.push_back(base(r, c));
  std::vector<double> angles;
  Eigen::Vector3d axis_sum = Eigen::Vector3d::Zero();
  for (int run = 0; run < kDraws; ++run) {
    const Draw d = DrawRun({spec}, {b}, 11, run)[0];
    const Eigen::Matrix3d R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d.value.values.data());
    ASSERT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    ASSERT_NEAR(R.determinant(), 1.0, 1e-12);
    // The angle of R base^T, measured independently of the draw's own column.
    const Eigen::AngleAxisd delta(R * base.transpose());
    ASSERT_LE(delta.angle() * 180.0 / M_PI, 15.0 + 1e-9);
    EXPECT_NEAR(delta.angle() * 180.0 / M_PI, d.column, 1e-7);
    angles.push_back(d.column);
    axis_sum += delta.axis();
  }
  EXPECT_NEAR(Mean(angles), 7.5, kMeanTol * 15.0 / std::sqrt(12.0));
  // A uniform axis has mean 0 (each component has sd 1/sqrt(3)).
  EXPECT_LT((axis_sum / kDraws).cwiseAbs().maxCoeff(), kMeanTol / std::sqrt(3.0));
}

TEST(Vary, OffsetLengthWithinBound) {
  const std::vector<double> v = Column("estimate.t=offset(0.05)", KeyValue{{0.1, 0.2, 1.0}, {3}});
  for (double x : v) {
    EXPECT_GE(x, 0.0);
    EXPECT_LE(x, 0.05);
  }
  EXPECT_NEAR(Mean(v), 0.025, kMeanTol * 0.05 / std::sqrt(12.0));
}

TEST(Vary, ChoiceEachValueEquallyOften) {
  const VarySpec spec = Spec("sim.mode=choice(\"continuous\", \"sampled\", \"sampled\")");
  ASSERT_EQ(spec.choices.size(), 3u);
  int continuous = 0;
  for (int r = 0; r < kDraws; ++r) continuous += DrawRun({spec}, {KeyValue{}}, 3, r)[0].choice == "\"continuous\"";
  EXPECT_NEAR(continuous / double(kDraws), 1.0 / 3.0, 5 * std::sqrt(2.0 / 9.0 / kDraws));
}

TEST(Vary, ARunsDrawsDependOnSeedAndIndexOnly) {
  const std::vector<VarySpec> specs = {Spec("a.b=uniform(0,1)"), Spec("c.d=normal(0,1)")};
  const std::vector<KeyValue> bases(2);
  const std::vector<Draw> a = DrawRun(specs, bases, 5, 123);
  DrawRun(specs, bases, 5, 7);  // other runs in between change nothing
  const std::vector<Draw> b = DrawRun(specs, bases, 5, 123);
  EXPECT_EQ(a[0].Toml(), b[0].Toml());
  EXPECT_EQ(a[1].Toml(), b[1].Toml());
  EXPECT_NE(a[0].Toml(), DrawRun(specs, bases, 6, 123)[0].Toml());
  EXPECT_NE(a[0].Toml(), DrawRun(specs, bases, 5, 124)[0].Toml());
  // The stated mixing (vary.hpp): SplitMix64 of SplitMix64(seed) ^ run, values by hand.
  // SplitMix64(0) = 0xe220a8397b1dcdaf is the generator's published first output from state 0;
  // the rest computed with Python's integers.
  EXPECT_EQ(RunSeed(0, 0), 0xa706dd2f4d197e6full);
  EXPECT_EQ(RunSeed(42, 1000), 0xaa2ae9b7c25b76dfull);
}

TEST(Vary, BadSpecsSayWhatWasExpected) {
  VarySpec s;
  std::string why;
  for (const char* bad : {"estimate.au", "estimate.au=gauss(1,2)", "estimate.au=uniform(2,1)", "estimate.au=uniform(1)",
                          "estimate.au=normal(1,-1)", "estimate.au=relative(150)", "estimate.R=rotation(0)",
                          "au=uniform(1,2)", "estimate.au=uniform(nan,2)", "estimate.au=choice()"}) {
    EXPECT_FALSE(ParseVary(bad, &s, &why)) << bad;
    EXPECT_FALSE(why.empty()) << bad;
  }
  ASSERT_TRUE(ParseVary("estimate.R=rotation(10)", &s, &why));
  EXPECT_FALSE(CheckBase(s, Number(1.0), &why));
  ASSERT_TRUE(ParseVary("estimate.au=relative(10)", &s, &why));
  EXPECT_FALSE(CheckBase(s, KeyValue{{1, 2, 3}, {3}}, &why));
}

TEST(Vary, PerturbationShortcutsAreTheseSpecs) {
  const std::vector<VarySpec> specs = PerturbationSpecs(20, 15, 0.01);
  std::vector<std::string> texts;
  for (const VarySpec& s : specs) texts.push_back(s.text);
  EXPECT_EQ(texts, (std::vector<std::string>{"estimate.au=relative(20)", "estimate.av=relative(20)",
                                             "estimate.u0=relative(20)", "estimate.v0=relative(20)",
                                             "estimate.R=rotation(15)", "estimate.t=offset(0.01)"}));
  EXPECT_TRUE(PerturbationSpecs(0, 0, 0).empty());
}

TEST(CampaignStatistics, WilsonIntervalByHand) {
  // k = 8, n = 10, z = 1.959964: centre (0.8 + 0.19207) / 1.38415 = 0.71674, half
  // 1.41600 * sqrt(0.016 + 0.0096036) = 0.22658 (Wilson 1927; by hand).
  const auto [lo, hi] = WilsonInterval(8, 10);
  EXPECT_NEAR(lo, 0.49016, 1e-4);
  EXPECT_NEAR(hi, 0.94331, 1e-4);
  const auto [lo0, hi0] = WilsonInterval(0, 20);
  EXPECT_EQ(lo0, 0.0);
  EXPECT_NEAR(hi0, 0.16113, 1e-4);  // z^2 / (n + z^2)
}

TEST(CampaignStatistics, PercentilesInterpolateOrderStatistics) {
  const std::vector<double> v = {1, 2, 3, 4, 10};
  EXPECT_DOUBLE_EQ(Percentile(v, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(Percentile(v, 0.95), 4.0 + 0.8 * 6.0);  // h = 3.8
  EXPECT_DOUBLE_EQ(Percentile(v, 0.05), 1.2);
  EXPECT_TRUE(std::isnan(Percentile({}, 0.5)));
}

}  // namespace
}  // namespace uvs
