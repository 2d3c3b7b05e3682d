// The certificate's proven bound (issue 13): interval primitives contain point values, the
// branch and bound never exceeds boundary values found by an independent sampler, it finds the
// thesis-experiment boundary that the old multi-start missed, and the sampler catches a search
// that skips a constraint family. Compiled with -frounding-math (Interval operations).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "io/scenario_io.hpp"
#include "tests/common/random_scenarios.hpp"
#include "verify/boundary_search.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/interval.hpp"
#include "verify/verify.hpp"

namespace uvs {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---- Interval primitives against long double and exact error terms (no MPFR).

TEST(Certificate, DirectedRoundingIsActiveInsideAnUpwardRoundingScope) {
  // 1/3 is not a double: a rigorous enclosure has two different ends, and 1 + 1e-30 lies above 1.
  UpwardRounding up;
  const Interval third = Interval(1.0) / Interval(3.0);
  EXPECT_LT(third.lower(), third.upper());
  const Interval sum = Interval(1.0) + Interval(1e-30);
  EXPECT_EQ(sum.lower(), 1.0);
  EXPECT_GT(sum.upper(), 1.0);
}

TEST(Certificate, IntervalPrimitivesContainEveryPointValueOnTenThousandRandomBoxes) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int checked = 0;
  for (int b = 0; b < 10000; ++b) {
    // Centres in [-10, 10], widths log-uniform from 1e-12 to 8 rad (more than a period).
    const double c = -10 + 20 * u(rng), w = std::pow(10.0, -12 + 13 * u(rng)) * (u(rng) < 0.05 ? 8 : 1);
    const double lo = c - 0.5 * w, hi = c + 0.5 * w;
    const double lo2 = -3 + 6 * u(rng), hi2 = lo2 + std::pow(10.0, -6 + 7 * u(rng));
    Interval s, co, prod, sum;
    {
      UpwardRounding up;
      const Interval X(lo, hi), Y(lo2, hi2);
      s = sin(X);
      co = cos(X);
      prod = X * Y;
      sum = X + Y;
    }
    for (int k = 0; k < 4; ++k) {
      const double x = k == 0 ? lo : (k == 1 ? hi : lo + (hi - lo) * u(rng));
      const double y = k == 0 ? lo2 : (k == 1 ? hi2 : lo2 + (hi2 - lo2) * u(rng));
      const long double sx = std::sin(static_cast<long double>(x)), cx = std::cos(static_cast<long double>(x));
      ASSERT_TRUE(s.lower() <= sx && sx <= s.upper()) << "sin [" << lo << ", " << hi << "] at " << x;
      ASSERT_TRUE(co.lower() <= cx && cx <= co.upper()) << "cos [" << lo << ", " << hi << "] at " << x;
      // x y = p + e exactly (fma); inside [lo, hi] iff p is inside, or on an end with e on the right side.
      const double p = x * y, e = std::fma(x, y, -p);
      ASSERT_TRUE((p > prod.lower() || (p == prod.lower() && e >= 0)) && (p < prod.upper() || (p == prod.upper() && e <= 0)))
          << x << " * " << y;
      const double q = x + y, bb = q - x, f = (x - (q - bb)) + (y - bb);  // TwoSum: x + y = q + f exactly
      ASSERT_TRUE((q > sum.lower() || (q == sum.lower() && f >= 0)) && (q < sum.upper() || (q == sum.upper() && f <= 0)))
          << x << " + " << y;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 40000);
}

Scenario ThesisExperimentContinuous() {
  return LoadScenarioPreset("thesis-experiment", {"sim.mode=continuous", "sim.velocity=exact", "noise.quantize=false"});
}

TEST(Certificate, ProjectionEnclosuresContainPointValuesOnRandomJointBoxes) {
  // g_j and E over random boxes of the thesis arm, against the core evaluated in long double.
  const Scenario s = ThesisExperimentContinuous();
  const BoundaryProblem bp = BoundaryProblem::FromScenario(s, 10.0, 0.5);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int feasible = 0, mean_value = 0;
  for (int b = 0; b < 2000; ++b) {
    VectorNd lo(3), hi(3);
    for (int k = 0; k < 3; ++k) {
      const double c = s.task.q0(k) + 3 * (2 * u(rng) - 1), w = std::pow(10.0, -9 + 9.5 * u(rng));
      lo(k) = c - 0.5 * w;
      hi(k) = c + 0.5 * w;
    }
    BoxEnclosure enc;
    EncloseOnBox(bp, lo, hi, &enc);
    mean_value += enc.mean_value;
    for (int t = 0; t < 5; ++t) {
      VecN<long double> q(3);
      for (int k = 0; k < 3; ++k) q(k) = t == 0 ? lo(k) : (t == 1 ? hi(k) : lo(k) + (hi(k) - lo(k)) * u(rng));
      RobotData<long double> ws;
      Numerators<long double> c;
      ComputeNumerators(bp, q, &ws, &c);
      bool in = true;
      for (int j = 0; j < kSides * bp.p; ++j) {
        const long double g = Constraint(bp, c, j);
        ASSERT_TRUE(enc.g_lo[j] <= g && g <= enc.g_hi[j]) << "g" << j << " box " << b;
        in = in && g >= 0;
      }
      bool deep = true;
      for (int i = 0; i < bp.p; ++i) deep = deep && c.z[i] >= bp.min_depth;
      if (!deep) continue;  // E is enclosed at feasible depths only
      const long double E = ImageTermOf(bp, c);
      ASSERT_TRUE(enc.E_lo <= E && E <= enc.E_hi) << "E box " << b << ": " << enc.E_lo << " " << (double)E << " "
                                                  << enc.E_hi;
      feasible += in;
    }
  }
  EXPECT_GT(feasible, 20);      // some samples inside the safe set,
  EXPECT_GT(mean_value, 1000);  // and the mean-value forms exercised
}

// ---- An independent oracle: boundary points by bisection along rays from q0, through
// ProjectFeatures (the division form) and ImageTerm, none of the branch and bound's code.
struct RayMinimum {
  double E = kInf;
  int side = -1;  ///< the side crossed at the minimum (0-4)
  int crossings = 0;
};

RayMinimum RayOracle(const Scenario& s, double margin, double min_depth, int rays, unsigned seed) {
  const Vector12d theta = s.camera.Theta();
  const double W = s.camera.width, H = s.camera.height;
  auto violated = [&](const VectorNd& q) {  // the first violated side, or -1
    const Image im = ProjectFeatures(s.robot, s.features, theta, q);
    for (int i = 0; i < s.features.p(); ++i) {
      if (!(im.z(i) >= min_depth)) return 4;
      const double uu = im.xi(2 * i), vv = im.xi(2 * i + 1);
      if (uu < margin) return 0;
      if (uu > W - margin) return 1;
      if (vv < margin) return 2;
      if (vv > H - margin) return 3;
    }
    return -1;
  };
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int n = s.robot.n();
  const VectorNd q0 = s.task.q0;
  RayMinimum best;
  for (int r = 0; r < rays; ++r) {
    VectorNd d(n);
    for (int k = 0; k < n; ++k) d(k) = normal(rng);
    d /= d.norm();
    double in = 0, out = -1;
    for (double t = 0.04; t < M_PI * std::sqrt(double(n)); t += 0.04) {
      if (violated(q0 + t * d) >= 0) {
        out = t;
        break;
      }
      in = t;
    }
    if (out < 0) continue;
    for (int it = 0; it < 45; ++it) {
      const double t = 0.5 * (in + out);
      (violated(q0 + t * d) >= 0 ? out : in) = t;
    }
    ++best.crossings;
    const double E = ImageTerm(s, q0 + in * d);
    if (E < best.E) best = RayMinimum{E, violated(q0 + out * d), best.crossings};
  }
  return best;
}

constexpr long kBoxes = 20000;  // per search (about 1 s of CPU)

struct RandomCase {
  Scenario s;
  double margin, min_depth;
};

// thesis-sim2 variations with an image; every third one puts the depth limit just below q0's
// depths, so that the depth surface holds the minimum.
RandomCase MakeRandomCase(int seed) {
  std::mt19937_64 rng(1000 + seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RandomCase c{RandomScenario(seed, {"camera.image_size=[" + std::to_string(600 + int(400 * u(rng))) + ", " +
                                         std::to_string(700 + int(400 * u(rng))) + "]"}),
               std::floor(40 * u(rng)), 0.3};
  if (seed % 3 == 0) {
    const Image im = ProjectFeatures(c.s.robot, c.s.features, c.s.camera.Theta(), c.s.task.q0);
    c.min_depth = im.z.minCoeff() - 0.02 - 0.1 * u(rng);
  }
  return c;
}

// A box budget, not a time budget: the same result on a loaded machine.
double LowerBound(const RandomCase& c, double upper, long max_boxes,
                  std::array<bool, kSides> sides = {{true, true, true, true, true}}) {
  const BoundaryProblem bp = BoundaryProblem::FromScenario(c.s, c.margin, c.min_depth);
  const VectorNd lo = c.s.task.q0.array() - (M_PI + 1e-6), hi = c.s.task.q0.array() + (M_PI + 1e-6);
  BranchAndBoundOptions o;
  o.time_budget_s = 120;  // a guard only
  o.max_boxes = max_boxes;
  o.gap_target = 1e-2;
  o.sides = sides;
  BranchAndBoundSummary sum;
  BoundaryLowerBound(o, bp, lo, hi, upper, &sum);
  if (std::getenv("UVS_TEST_VERBOSE")) std::printf("%s\n", sum.BriefReport().c_str());
  return sum.lower_bound;
}

TEST(Certificate, LowerBoundNeverExceedsSampledBoundaryValuesOnTwentyRandomScenarios) {
  // Budget: kBoxes boxes each (the bound is valid whenever it stops). The sampler's
  // minimum is an upper bound of c* up to the bisection's 1e-15 rad; the relative slack 1e-9 is
  // that times |grad E| / E with a wide margin.
  int depth_cases = 0, tested = 0, tight = 0;
  for (int seed = 1; seed <= 20; ++seed) {
    const RandomCase c = MakeRandomCase(seed);
    const RayMinimum oracle = RayOracle(c.s, c.margin, c.min_depth, 10000, seed);
    if (oracle.crossings == 0) continue;
    ++tested;
    // Incumbent 2x the sampled minimum: the search must then raise its bound to c* itself,
    // past any sampled value if it were unsound.
    const double lower = LowerBound(c, 2 * oracle.E, kBoxes);
    EXPECT_LE(lower, oracle.E * (1 + 1e-9)) << "seed " << seed << ": side " << oracle.side;
    if (std::getenv("UVS_TEST_VERBOSE")) std::printf("seed %d: lower %.6g sampled %.6g side %d\n", seed, lower, oracle.E, oracle.side);
    EXPECT_GE(lower, 0.0);
    tight += lower >= 0.9 * oracle.E;
    depth_cases += oracle.side == 4;
  }
  EXPECT_GE(tested, 18);
  EXPECT_GE(depth_cases, 3);  // the depth family is exercised
  EXPECT_GE(tight, 10);       // and the bound is not vacuous
}

TEST(Certificate, TheSamplerCatchesABranchAndBoundThatSkipsAConstraintFamily) {
  // The mutation: one side's surfaces not searched (still bounding feasibility). On a case whose
  // sampled minimum is on that side, the mutant's "bound" exceeds a real boundary value.
  std::array<int, kSides> cases{}, caught{};
  for (int seed = 1; seed <= 20; ++seed) {
    const RandomCase c = MakeRandomCase(seed);
    const RayMinimum oracle = RayOracle(c.s, c.margin, c.min_depth, 2000, seed);
    if (oracle.side < 0 || cases[oracle.side] > 0) continue;
    ++cases[oracle.side];
    std::array<bool, kSides> sides{{true, true, true, true, true}};
    sides[oracle.side] = false;
    const double mutant = LowerBound(c, 2 * oracle.E, kBoxes, sides);
    caught[oracle.side] += mutant > oracle.E * (1 + 1e-9);
  }
  EXPECT_EQ(caught, cases);
  EXPECT_EQ(cases[4], 1);                                  // the depths,
  EXPECT_GE(cases[0] + cases[1] + cases[2] + cases[3], 1);  // and at least one pixel family
}

TEST(Certificate, SixJointsStillGiveASoundBoundOnAShortBudget) {
  // n > 3 (the N = kMaxJoints instantiation): far from closing in 3000 boxes, but still below
  // every sampled boundary value.
  RandomCase c{LoadScenarioPreset("thesis-sim2", {"robot.preset=\"puma560-std\"", "task.q0=[0.1,0.2,-0.1,0.1,0.2,0.1]",
                                                  "task.desired_q=[0.15,0.25,-0.05,0.1,0.2,0.1]",
                                                  "task.dq0=[0,0,0,0,0,0]", "camera.image_size=[800,1000]"}),
               0.0, 0.3};
  const RayMinimum oracle = RayOracle(c.s, c.margin, c.min_depth, 2000, 5);
  ASSERT_GT(oracle.crossings, 0);
  const double lower = LowerBound(c, oracle.E, 3000);
  EXPECT_LE(lower, oracle.E * (1 + 1e-9));
  EXPECT_GE(lower, 0.0);
}

TEST(Certificate, ThesisExperimentFindsTheBottomBorderTheMultiStartMissed) {
  // Issue 13: point 3 reaches v = 576 with E = 1.6367 at q = (1.795, -0.482, 0.816), where the old
  // search reported c* = 1.8713. The proven bound must lie below, and the witness too.
  const Scenario s = ThesisExperimentContinuous();
  VerifyOptions o;
  o.margin_px = 0;
  o.min_depth = 0.5;
  o.certificate_budget_s = 30;  // a guard: the search stops at the 1 % gap first (4 s here)
  o.certificate_gap = 1e-2;
  const Certificate c = CertifyRegion(o, s);
  ASSERT_TRUE(c.computed) << c.reason;
  VectorNd q(3);
  q << 1.795029151668324, -0.4817009793224463, 0.816450287273691;
  const double E_issue = ImageTerm(s, q);
  EXPECT_NEAR(E_issue, 1.6367, 1e-4);
  EXPECT_LE(c.c_star_lower, 1.63675);
  EXPECT_EQ(c.c_star, c.c_star_lower);
  ASSERT_TRUE(c.has_upper);
  EXPECT_LE(c.c_star_upper, 1.6368);
  EXPECT_LE(c.c_star_lower, c.c_star_upper * (1 + 1e-12));
  EXPECT_LT(c.gap_relative, 0.05);
  // The witness is a real boundary configuration: its constraint active, every feature inside.
  const Image im = ProjectFeatures(s.robot, s.features, s.camera.Theta(), c.boundary_q);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(im.xi(2 * i), -1e-6);
    EXPECT_LE(im.xi(2 * i), 768 + 1e-6);
    EXPECT_GE(im.xi(2 * i + 1), -1e-6);
    EXPECT_LE(im.xi(2 * i + 1), 576 + 1e-6);
    EXPECT_GE(im.z(i), 0.5 - 1e-9);
  }
  EXPECT_LT(c.boundary_residual, 1e-6);
  EXPECT_NEAR(ImageTerm(s, c.boundary_q), c.c_star_upper, 1e-9 * c.c_star_upper);
  EXPECT_GT(c.boxes_processed, 0);
}

}  // namespace
}  // namespace uvs
