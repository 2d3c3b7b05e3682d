// The closed loop under CVODES: the Lyapunov identity along trajectories (and its failure
// for a wrong law), closed-form cases, sampled-data convergence order, reproducibility,
// every stop reason, and no heap allocation in the right-hand side.
#include <algorithm>
#include <atomic>
#include <iostream>
#include <cstdlib>
#include <new>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "io/scenario_io.hpp"
#include "core/controller.hpp"
#include "sim/closed_loop.hpp"
#include "sim/simulate.hpp"
#include "verify/lyapunov.hpp"
#include "tests/common/random_scenarios.hpp"

// Counts every heap allocation of the process, for the no-allocation test. GCC cannot see that
// these replacements pair malloc with free and warns; the pairing is right.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
// Over-aligned types (Eigen's fixed-size members) come through the aligned forms.
void* operator new(std::size_t n, std::align_val_t a) {
  ++g_allocations;
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace uvs {
namespace {

// spec §7: with integration tolerance rtol the identity holds to about rtol; a correct law
// stays below 100 rtol, and V rises by no more than 10 rtol V(0).
constexpr double kIdentityFactor = 100.0;
constexpr double kRiseFactor = 10.0;

SimulationResult RunSim(const Scenario& s, LawVariant law = LawVariant::kCorrect) {
  SimulationOptions o;
  o.law = law;
  SimulationResult r;
  Simulate(o, s, &r);
  return r;
}

void ExpectIdentityHolds(const Scenario& s, const SimulationResult& r, const std::string& what) {
  ASSERT_TRUE(r.summary.status == SimulationStatus::kConverged ||
              r.summary.status == SimulationStatus::kNotConverged)
      << what << ": " << r.summary.reason;
  const LyapunovIdentity id = MeasureLyapunovIdentity(r.trajectory);
  ASSERT_TRUE(id.valid);
  EXPECT_LT(id.residual, kIdentityFactor * s.sim.rtol)
      << what << ": residual " << id.residual << " at t = " << id.t_worst;
  EXPECT_LE(id.max_rise, kRiseFactor * s.sim.rtol * id.V0)
      << what << ": V rose by " << id.max_rise << " at t = " << id.t_rise;
  EXPECT_GT(id.dissipated, 0.0) << what;
}

double Col(const SimulationResult& r, const std::string& name, std::size_t row) {
  const int c = r.trajectory.Column(name);
  EXPECT_GE(c, 0) << name;
  return r.trajectory.rows.at(row).at(c);
}

TEST(Simulate, PresetsRunAsTheScenarioNotesSay) {
  const SimulationResult s1 = RunSim(LoadScenarioPreset("thesis-sim1"));
  EXPECT_EQ(s1.summary.status, SimulationStatus::kNotConverged);
  EXPECT_NEAR(s1.summary.max_error_px, 243.0, 1.0);   // starts near 243 px
  EXPECT_NEAR(s1.summary.final_error_px, 229.0, 1.0); // creeps to about 229 px in 20 s
  const SimulationResult s2 = RunSim(LoadScenarioPreset("thesis-sim2"));
  EXPECT_EQ(s2.summary.status, SimulationStatus::kConverged) << s2.summary.reason;
  ASSERT_TRUE(s2.summary.convergence_time_s);
  EXPECT_GT(*s2.summary.convergence_time_s, 40.0);  // "inside 1 px after about a minute"
  EXPECT_LT(*s2.summary.convergence_time_s, 80.0);
  EXPECT_NEAR(s2.summary.V0, 1.26e5, 0.02e5);       // spec §7: V(0) about 1.3e5
}

TEST(Simulate, LyapunovIdentityOnPresetsInContinuousMode) {
  for (const char* name : {"thesis-sim1", "thesis-sim2"}) {
    const Scenario s = LoadScenarioPreset(name);
    ExpectIdentityHolds(s, RunSim(s), name);
  }
  // The experiment preset, run continuously and without quantization.
  const Scenario e = LoadScenarioPreset(
      "thesis-experiment", {"sim.mode=continuous", "sim.velocity=exact", "noise.quantize=false",
                            "sim.duration=10"});
  ExpectIdentityHolds(e, RunSim(e), "thesis-experiment continuous");
}

TEST(Simulate, LyapunovIdentityOnTwentyRandomScenarios) {
  for (int seed = 1; seed <= 20; ++seed) {
    const Scenario s = RandomScenario(seed);
    const SimulationResult r = RunSim(s);
    ExpectIdentityHolds(s, r, "seed " + std::to_string(seed));
    std::cout << "seed " << seed << ": " << ToString(r.summary.status) << ", identity residual "
              << MeasureLyapunovIdentity(r.trajectory).residual << "\n";
  }
}

TEST(Simulate, LyapunovIdentityWithRecordedAndOfflineHistory) {
  const Scenario rec = RandomScenario(3, {"adaptation.history=recorded", "adaptation.record_period=0.1",
                                          "adaptation.record_max=8"});
  const SimulationResult r = RunSim(rec);
  ExpectIdentityHolds(rec, r, "recorded");
  EXPECT_GE(r.history.size(), 2u);
  // Offline: samples from a calibration motion, given up front.
  std::string text = ScenarioToToml(LoadScenarioPreset("thesis-sim2", {"sim.duration=5"}));
  text.replace(text.find("history = \"current\""), 19, "history = \"offline\"");
  const Scenario base = LoadScenarioPreset("thesis-sim2");
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int k = 0; k < 6; ++k) {
    VectorNd q = base.task.q0;
    for (int i = 0; i < 3; ++i) q(i) += u(rng);
    const Eigen::VectorXd px = ProjectFeatures(base.robot, base.features, base.camera.Theta(), q).xi;
    text += "\n[[adaptation.samples]]\nq = " + Vec(q) + "\npixels = [";
    for (int i = 0; i < 3; ++i)
      text += (i ? ", [" : "[") + std::to_string(px(2 * i)) + ", " + std::to_string(px(2 * i + 1)) + "]";
    text += "]\n";
  }
  const Scenario off = ParseScenario(text, "offline");
  ExpectIdentityHolds(off, RunSim(off), "offline");
}

TEST(Simulate, WrongLawFailsTheIdentityCheckWhileVStillFalls) {
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"sim.duration=10"});
  for (LawVariant law : {LawVariant::kNoHalfTerm, LawVariant::kHalfTermFlipped,
                         LawVariant::kTorqueFromTrueTheta, LawVariant::kAdaptationK1Doubled}) {
    const SimulationResult r = RunSim(s, law);
    const LyapunovIdentity id = MeasureLyapunovIdentity(r.trajectory);
    std::cout << "variant " << static_cast<int>(law) << ": identity residual " << id.residual << "\n";
    EXPECT_GT(id.residual, kIdentityFactor * s.sim.rtol) << "variant " << static_cast<int>(law);
    // V still falls overall: "never increases" alone would not catch the wrong law.
    EXPECT_LT(r.summary.V_final, r.summary.V0) << "variant " << static_cast<int>(law);
  }
}

// ---- Closed-form cases

TEST(Simulate, AdaptationAloneAtRestIsAMatrixExponential) {
  // Kp = 0, at rest: tau = G exactly, the arm does not move, and theta-hat-dot = -K2 Y^T Y theta-hat
  // with the constant Y of the resting pose: theta-hat(t) = exp(-K2 Y^T Y t) theta-hat(0).
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"gains.Kp=0", "gains.K2=2e-6", "sim.duration=3"});
  const SimulationResult r = RunSim(s);
  RobotData<double> rd;
  ComputeKinematics(s.robot, s.task.q0, &rd);
  FeatureData<double> fd;
  ComputeFeatures(s.features, rd, &fd);
  const Eigen::VectorXd xi = ProjectFeatures(s.robot, s.features, s.camera.Theta(), s.task.q0).xi;
  Matrix12d YtY = Matrix12d::Zero();
  for (int i = 0; i < fd.p; ++i) {
    const Mat2x12<double> Y = ProjectionRegressor<double>(fd.x[i], xi.segment<2>(2 * i));
    YtY += Y.transpose() * Y;
  }
  Eigen::SelfAdjointEigenSolver<Matrix12d> es(YtY);
  const Vector12d th0 = s.estimate.Theta();
  double worst = 0.0;
  for (std::size_t k = 0; k < r.trajectory.rows.size(); ++k) {
    const double t = Col(r, "t", k);
    const Vector12d exact = es.eigenvectors() *
                            (-s.gains.K2 * t * es.eigenvalues().array()).exp().matrix().asDiagonal() *
                            es.eigenvectors().transpose() * th0;
    Vector12d sim;
    for (int j = 0; j < 12; ++j) sim(j) = Col(r, "theta" + std::to_string(j + 1), k);
    worst = std::max(worst, (sim - exact).norm() / th0.norm());
    EXPECT_EQ(Col(r, "dq1", k), 0.0);  // tau = G exactly: nothing moves
  }
  // The decay is real (the fastest mode falls by orders of magnitude) ...
  EXPECT_GT(s.gains.K2 * 3.0 * es.eigenvalues().maxCoeff(), 5.0);
  // ... and tracked to the integration tolerance (rtol 1e-8, atol 1e-10 on |theta| ~ 1e3).
  EXPECT_LT(worst, 1e-6);
}

const char* kOneJoint = R"(name = "one-joint"
[robot]
name = "turntable"
[[robot.links]]
alpha = 0
a = 0
d = 0
m = 2.0
com = [0.1, 0.05, 0.0]
inertia = [0.01, 0.02, 0.03]
[camera]
au = 800
av = 800
u0 = 320
v0 = 240
R = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
t = [0, 0, 2]
[estimate]
au = 700
av = 900
u0 = 300
v0 = 250
R = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
t = [0, 0, 2.2]
[features]
points = [[0.2, 0, 0], [0.25, 0.05, 0], [0.2, 0.05, 0.05]]
[task]
q0 = [0.0]
dq0 = [2.0]
desired_q = [0.0]
[gains]
Kp = 0
Kv = 0.05
K1 = 1.0
K2 = 0.0
[sim]
duration = 4.0
)";

TEST(Simulate, OneJointTurntableSlowsExponentially) {
  // A vertical axis: G = 0, C = 0, H = Izz + m (cx^2 + cy^2); with Kp = 0 the torque is
  // -Kv qdot, so qdot(t) = qdot0 exp(-Kv t / H).
  const Scenario s = ParseScenario(kOneJoint, "one-joint");
  const double H = 0.03 + 2.0 * (0.1 * 0.1 + 0.05 * 0.05);
  const SimulationResult r = RunSim(s);
  ASSERT_EQ(r.summary.status, SimulationStatus::kNotConverged) << r.summary.reason;
  double worst = 0.0;
  for (std::size_t k = 0; k < r.trajectory.rows.size(); ++k) {
    const double t = Col(r, "t", k);
    const double exact_dq = 2.0 * std::exp(-0.05 * t / H);
    const double exact_q = 2.0 * H / 0.05 * (1.0 - std::exp(-0.05 * t / H));
    worst = std::max(worst, std::abs(Col(r, "dq1", k) - exact_dq) / 2.0);
    worst = std::max(worst, std::abs(Col(r, "q1", k) - exact_q) / exact_q * (t > 0));
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(Col(r, "dq1", r.trajectory.rows.size() - 1), 2.0 * std::exp(-3.0));  // it slowed
}

// ---- Sampled mode

double FinalStateDistance(const SimulationResult& a, const SimulationResult& b) {
  const std::vector<double>& ra = a.trajectory.rows.back();
  const std::vector<double>& rb = b.trajectory.rows.back();
  double d = 0.0;
  for (int i = 1; i <= 6; ++i) d = std::max(d, std::abs(ra[i] - rb[i]));  // q and qdot
  return d;
}

TEST(Simulate, SampledTendsToContinuousAtFirstOrder) {
  const std::vector<std::string> common = {"sim.duration=2", "sim.output_period=0.02"};
  const SimulationResult cont = RunSim(LoadScenarioPreset("thesis-sim2", common));
  std::vector<double> err;
  for (double Ts : {0.008, 0.004, 0.002}) {
    std::vector<std::string> o = common;
    o.push_back("sim.mode=sampled");
    o.push_back("sim.sample_period=" + std::to_string(Ts));
    err.push_back(FinalStateDistance(RunSim(LoadScenarioPreset("thesis-sim2", o)), cont));
  }
  // A zero-order hold of the image terms is first order in T_s: halving T_s halves the error.
  for (int i = 0; i + 1 < 3; ++i) {
    const double ratio = err[i] / err[i + 1];
    EXPECT_GT(ratio, 1.7) << "T_s step " << i << ": " << err[i] << " -> " << err[i + 1];
    EXPECT_LT(ratio, 2.3) << "T_s step " << i << ": " << err[i] << " -> " << err[i + 1];
  }
  EXPECT_LT(err.back(), 1e-3);
}

TEST(Simulate, SameSeedGivesBitIdenticalOutput) {
  const std::vector<std::string> o = {"sim.duration=1", "sim.mode=sampled", "sim.sample_period=0.01",
                                      "sim.joint_period=0.002", "sim.velocity=difference",
                                      "noise.pixel_sigma=0.5", "noise.quantize=true", "noise.seed=42"};
  const SimulationResult a = RunSim(LoadScenarioPreset("thesis-sim2", o));
  const SimulationResult b = RunSim(LoadScenarioPreset("thesis-sim2", o));
  ASSERT_EQ(a.trajectory.rows.size(), b.trajectory.rows.size());
  for (std::size_t k = 0; k < a.trajectory.rows.size(); ++k)
    for (std::size_t c = 0; c < a.trajectory.rows[k].size(); ++c) {
      const double x = a.trajectory.rows[k][c], y = b.trajectory.rows[k][c];
      ASSERT_TRUE(x == y || (std::isnan(x) && std::isnan(y))) << "row " << k << " col " << c;
    }
  // Quantized measurements are whole pixels; a different seed gives other measurements.
  const double mu = Col(a, "mu1", 10);
  EXPECT_EQ(mu, std::round(mu));
  std::vector<std::string> o2 = o;
  o2.back() = "noise.seed=43";
  const SimulationResult c = RunSim(LoadScenarioPreset("thesis-sim2", o2));
  bool differs = false;
  for (std::size_t k = 0; k < c.trajectory.rows.size() && !differs; ++k)
    differs = Col(c, "mu1", k) != Col(a, "mu1", k);
  EXPECT_TRUE(differs);
}

TEST(Simulate, NoiseFollowsTheSpecifiedBoxMuller) {
  // mt19937_64(seed), 53-bit uniforms, z = sqrt(-2 ln(1 - u1)) cos(2 pi u2), per camera instant
  // in the order u1, v1, u2, ...: the first measurement is the true pixel plus sigma z.
  const double sigma = 0.7;
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"sim.duration=0.01", "sim.mode=sampled",
                                                        "noise.pixel_sigma=0.7", "noise.seed=9"});
  const SimulationResult r = RunSim(s);
  std::mt19937_64 rng(9);
  auto uniform = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  const Eigen::VectorXd xi = ProjectFeatures(s.robot, s.features, s.camera.Theta(), s.task.q0).xi;
  for (int i = 0; i < 6; ++i) {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
    const std::string col = (i % 2 ? "mv" : "mu") + std::to_string(i / 2 + 1);
    EXPECT_DOUBLE_EQ(Col(r, col, 0), xi(i) + sigma * z) << col;
  }
}

TEST(Simulate, DelayMeansNoImageBeforeTheDelayedSample) {
  // Camera delay d = 3 at T_s = 0.01: no image terms before t = 0.03 s, so with the arm at
  // rest and tau = G it does not move until then, and moves after.
  const SimulationResult r = RunSim(LoadScenarioPreset(
      "thesis-sim2", {"sim.duration=0.1", "sim.mode=sampled", "sim.sample_period=0.01",
                      "sim.delay_samples=3", "sim.output_period=0.01"}));
  for (std::size_t k = 0; k < r.trajectory.rows.size(); ++k) {
    const double t = Col(r, "t", k);
    if (t <= 0.03 + 1e-12) {
      EXPECT_EQ(Col(r, "dq1", k), 0.0) << "t = " << t;
    }
    if (t < 0.03 - 1e-12) {
      EXPECT_TRUE(std::isnan(Col(r, "mu1", k))) << "t = " << t;
    }
    if (t >= 0.05) {
      EXPECT_NE(Col(r, "dq1", k), 0.0) << "t = " << t;
    }
  }
}

TEST(Simulate, HeldTorqueLoopOfTheExperimentIsUnstable) {
  // The scenario notes: the whole torque loop held for 120 ms is violently unstable.
  const SimulationResult r = RunSim(LoadScenarioPreset("thesis-experiment", {"sim.joint_period=0.12", "sim.duration=5"}));
  EXPECT_EQ(r.summary.status, SimulationStatus::kStopped) << r.summary.reason;
  const SimulationResult ok = RunSim(LoadScenarioPreset("thesis-experiment", {"sim.duration=5"}));
  EXPECT_EQ(ok.summary.status, SimulationStatus::kNotConverged) << ok.summary.reason;
  EXPECT_LT(ok.summary.final_error_px, 0.5 * ok.summary.max_error_px);
}

// ---- History

TEST(Simulate, RecordedHistoryReachesRankElevenAndPointsAtTheTrueTheta) {
  const Scenario s = LoadScenarioPreset(
      "thesis-sim2", {"adaptation.history=recorded", "adaptation.record_max=10", "sim.duration=20"});
  const SimulationResult r = RunSim(s);
  int kept = 0;
  Matrix12d YtY = Matrix12d::Zero();
  for (const HistorySample& h : r.history) {
    if (!std::isnan(h.removed_at)) continue;
    ++kept;
    YtY += h.Y.transpose() * h.Y;
  }
  EXPECT_LE(kept, 10);
  std::vector<double> times;
  for (const HistorySample& h : r.history) times.push_back(h.t);
  EXPECT_EQ(times.front(), 0.0);  // the first candidate is at t = 0
  Eigen::MatrixXd stack(0, 12);
  for (const HistorySample& h : r.history)
    if (std::isnan(h.removed_at)) {
      stack.conservativeResize(stack.rows() + h.Y.rows(), 12);
      stack.bottomRows(h.Y.rows()) = h.Y;
    }
  EXPECT_EQ(RankOfStack(stack).rank, 11);
  // Noise-free samples: the null vector of the kept Y is theta itself. Raw Y^T Y has
  // eigenvalues spread over ~12 decades (spec §8: sigma_11/sigma_1 ~ 1e-6 on raw rows), so its
  // smallest eigenvector is only good to ~1e-4; the column-scaled stack Y D^-1, whose null
  // vector is D theta, gives it to ~1e-10.
  Eigen::VectorXd d = stack.colwise().norm().transpose();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(stack * d.cwiseInverse().asDiagonal(), Eigen::ComputeFullV);
  const Vector12d null = d.cwiseInverse().asDiagonal() * svd.matrixV().col(11);
  EXPECT_LT(ThetaAngle(null, s.camera.Theta()), 1e-8);
  // The law drives |Y_history theta-hat| down; the current rows alone (rank <= 6) do far less.
  const SimulationResult cur = RunSim(LoadScenarioPreset("thesis-sim2", {"sim.duration=20"}));
  auto theta_at = [](const SimulationResult& res, std::size_t row) {
    Vector12d th;
    for (int j = 0; j < 12; ++j) th(j) = Col(res, "theta" + std::to_string(j + 1), row);
    return th;
  };
  const Vector12d th0 = theta_at(r, 0), thr = theta_at(r, r.trajectory.rows.size() - 1),
                  thc = theta_at(cur, cur.trajectory.rows.size() - 1);
  const double start = th0.dot(YtY * th0), recorded = thr.dot(YtY * thr), current = thc.dot(YtY * thc);
  std::cout << "|Y_hist theta-hat|^2: start " << start << ", recorded " << recorded << ", current "
            << current << "\n";
  // Measured: start 6.8e6, recorded 7.5e5, current 1.5e6. The gain is about 2 and not more
  // because with the thesis's K2 the weak directions of Y^T Y (eigenvalues ~12 decades below
  // the largest) adapt over far more than 20 s, and samples accumulate along the motion.
  EXPECT_LT(recorded, 0.6 * current);
  EXPECT_LT(recorded, 0.2 * start);
}

TEST(Simulate, HistoryKeepsOnlySamplesThatRaiseTheRank) {
  SampleHistory h(3);
  const Scenario s = LoadScenarioPreset("thesis-sim2");
  RobotData<double> rd;
  ComputeKinematics(s.robot, s.task.q0, &rd);
  FeatureData<double> fd;
  ComputeFeatures(s.features, rd, &fd);
  const Eigen::VectorXd xi = ProjectFeatures(s.robot, s.features, s.camera.Theta(), s.task.q0).xi;
  EXPECT_TRUE(h.Offer(0.0, s.task.q0, fd, xi));
  EXPECT_FALSE(h.Offer(0.1, s.task.q0, fd, xi));  // the same instant again adds nothing
  EXPECT_EQ(h.kept(), 1);
  EXPECT_EQ(h.Rank().rank, 6);
}

// ---- Stops

TEST(Simulate, StopReasons) {
  // Depth: a turntable whose points pass through the camera's image plane.
  {
    const Scenario s = ParseScenario(kOneJoint, "depth",
                                     {"camera.R=[[1, 0, 0], [0, 0, -1], [0, 1, 0]]",
                                      "camera.t=[0, 0, 0.05]", "task.dq0=[-2.0]"});
    const SimulationResult r = RunSim(s);
    EXPECT_EQ(r.summary.status, SimulationStatus::kStopped);
    EXPECT_NE(r.summary.reason.find("minimum depth"), std::string::npos) << r.summary.reason;
    EXPECT_NEAR(Col(r, "z1", r.trajectory.rows.size() - 1), 1e-3, 1e-6);  // stopped on the root
    EXPECT_FALSE(r.trajectory.rows.empty());  // what was computed is kept
  }
  // Field of view: the turntable seen from above; the points' circle crosses the left border.
  {
    const Scenario s = ParseScenario(kOneJoint, "fov",
                                     {"camera.image_size=[640, 480]", "camera.u0=50", "task.dq0=[3.0]"});
    const SimulationResult r = RunSim(s);
    EXPECT_EQ(r.summary.status, SimulationStatus::kStopped);
    EXPECT_NE(r.summary.reason.find("left the image"), std::string::npos) << r.summary.reason;
  }
  // Outside the image from the start.
  {
    const Scenario s = ParseScenario(kOneJoint, "out", {"camera.image_size=[100, 100]"});
    const SimulationResult r = RunSim(s);
    EXPECT_EQ(r.summary.status, SimulationStatus::kStopped);
    EXPECT_NE(r.summary.reason.find("outside the image at t = 0"), std::string::npos) << r.summary.reason;
  }
  // Non-finite state: a velocity whose square overflows.
  {
    const Scenario s = LoadScenarioPreset("thesis-sim2", {"task.dq0=[1e200, 0, 0]"});
    const SimulationResult r = RunSim(s);
    EXPECT_EQ(r.summary.status, SimulationStatus::kStopped);
    EXPECT_NE(r.summary.reason.find("non-finite"), std::string::npos) << r.summary.reason;
  }
  // The solver's step budget.
  {
    SimulationOptions o;
    o.max_steps = 10;
    SimulationResult r;
    Simulate(o, LoadScenarioPreset("thesis-sim2"), &r);
    EXPECT_EQ(r.summary.status, SimulationStatus::kFailed);
    EXPECT_NE(r.summary.reason.find("more than 10 steps"), std::string::npos) << r.summary.reason;
  }
  // Stop on convergence, located to the requested tolerance.
  {
    const Scenario s = LoadScenarioPreset("thesis-sim2", {"sim.stop_on_convergence=true"});
    const SimulationResult r = RunSim(s);
    EXPECT_EQ(r.summary.status, SimulationStatus::kConverged);
    EXPECT_NEAR(r.summary.final_error_px, 1.0, 1e-4);
    ASSERT_TRUE(r.summary.convergence_time_s);
    EXPECT_NEAR(r.summary.t_final, *r.summary.convergence_time_s, 1e-12);
  }
}

TEST(Simulate, ConvergenceTimeIsLocatedOnTheDenseOutput) {
  const Scenario s = LoadScenarioPreset("thesis-sim2");
  const SimulationResult r = RunSim(s);
  ASSERT_TRUE(r.summary.convergence_time_s);
  const double tc = *r.summary.convergence_time_s;
  // The error crosses 1 px between the output rows around tc, and tc is not on the grid.
  double before = 0, after = 0;
  for (std::size_t k = 0; k + 1 < r.trajectory.rows.size(); ++k) {
    if (Col(r, "t", k) <= tc && Col(r, "t", k + 1) > tc) {
      auto err = [&](std::size_t row) {
        double e = 0;
        for (int i = 1; i <= 3; ++i)
          e = std::max(e, std::hypot(Col(r, "eu" + std::to_string(i), row), Col(r, "ev" + std::to_string(i), row)));
        return e;
      };
      before = err(k);
      after = err(k + 1);
    }
  }
  EXPECT_GT(before, 1.0);
  EXPECT_LE(after, 1.0);
  EXPECT_GT(std::abs(tc / 0.01 - std::round(tc / 0.01)), 1e-6);
}

// The run's peak |tau_j| (what torque limits are checked against) is the peak of the dense
// output, not of the step ends: against the output sampled every 0.1 ms (whose own miss is
// ~kappa (5e-5 s)^2 / 2, 1e-10 relative here), it is neither lower nor higher beyond 1e-9. The
// gains are a tuned point of thesis-sim2 whose joint-2 peak falls between step ends (sampled
// at step ends only it read 6.6e-7 low); the thesis gains' peaks are checked too.
TEST(Simulate, PeakTorquesAreThoseOfTheDenseOutput) {
  constexpr double kPeakRelTol = 1e-9;
  for (const std::vector<std::string>& gains :
       {std::vector<std::string>{"gains.Kp=2.5872690039921408e-05", "gains.Kv=[2.06900871359586, 0.0393335915008445, 0.547876805065915]",
                                 "gains.K1=0.900666244771747", "gains.K2=0.0126491106406735"},
        std::vector<std::string>{}}) {
    std::vector<std::string> o = gains;
    o.insert(o.end(), {"sim.duration=3", "sim.output_period=0.0001"});
    const Scenario s = LoadScenarioPreset("thesis-sim2", o);
    const SimulationResult r = RunSim(s);
    for (int j = 0; j < 3; ++j) {
      const int c = r.trajectory.Column("tau" + std::to_string(j + 1));
      double dense = 0;
      for (const std::vector<double>& row : r.trajectory.rows) dense = std::max(dense, std::abs(row[c]));
      EXPECT_GE(r.summary.max_abs_tau(j), dense * (1 - kPeakRelTol)) << "joint " << j + 1 << (gains.empty() ? " (thesis)" : "");
      EXPECT_LE(r.summary.max_abs_tau(j), dense * (1 + kPeakRelTol)) << "joint " << j + 1 << (gains.empty() ? " (thesis)" : "");
    }
  }
}

TEST(Simulate, FiniteDifferenceJacobianGivesTheSameTrajectory) {
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"sim.duration=5"});
  SimulationOptions o;
  SimulationResult ad, fd;
  Simulate(o, s, &ad);
  o.jacobian = JacobianMode::kFiniteDifference;
  Simulate(o, s, &fd);
  EXPECT_LT(FinalStateDistance(ad, fd), 1e-6);
  EXPECT_GT(ad.summary.solver.jac_evals, 0);
}

TEST(Simulate, InvalidOptionsThrow) {
  SimulationOptions o;
  o.min_depth = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  SimulationResult r;
  EXPECT_THROW(Simulate(o, LoadScenarioPreset("thesis-sim2"), &r), std::invalid_argument);
  EXPECT_EQ(SimulationSummary{}.status, SimulationStatus::kNotRun);
  EXPECT_EQ(SimulationSummary{}.reason, "not run");
}

TEST(Simulate, RightHandSideDoesNotAllocate) {
  const Scenario s = LoadScenarioPreset("thesis-sim2");
  Plant plant;
  plant.robot = &s.robot;
  plant.features = &s.features;
  plant.theta = s.camera.Theta();
  const ControllerModel model = MakeControllerModel(s);
  const Matrix12d YtY_history = Matrix12d::Zero();
  LoopController ctrl;
  ctrl.model = &model;
  ctrl.YtY_history = &YtY_history;
  auto ws = std::make_unique<LoopWorkspace<double>>();
  Eigen::VectorXd x(18), f(18);
  x << s.task.q0, Eigen::Vector3d(0.1, -0.2, 0.3), s.estimate.Theta();
  const long before = g_allocations.load();
  for (int k = 0; k < 10; ++k) ClosedLoopRhs(plant, ctrl, x.data(), f.data(), ws.get());
  // The controller with its own model (a mismatch) goes through a second workspace: no heap either.
  ctrl.shares_plant_model = false;
  for (int k = 0; k < 10; ++k) ClosedLoopRhs(plant, ctrl, x.data(), f.data(), ws.get());
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(f.allFinite());
}

TEST(Simulate, ProgressIsReportedWithTheTimeReached) {
  // Interval 0: every step reports; the times reached only grow, and end at the duration.
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"sim.duration=2"});
  SimulationOptions o;
  o.progress_interval_s = 0.0;
  std::vector<double> ts;
  o.progress = [&ts](double t, double wall) {
    ts.push_back(t);
    EXPECT_GE(wall, 0.0);
  };
  SimulationResult r;
  Simulate(o, s, &r);
  ASSERT_GT(ts.size(), 10u);
  EXPECT_TRUE(std::is_sorted(ts.begin(), ts.end()));
  EXPECT_NEAR(ts.back(), 2.0, 1e-9);
  EXPECT_EQ(static_cast<long>(ts.size()), r.summary.solver.steps);
  o.progress_interval_s = -1;
  EXPECT_THROW(Simulate(o, s, &r), std::invalid_argument);
}

TEST(Simulate, ControllerStepsDoNotAllocate) {
  // After construction, the step functions of a robot loop touch only fixed-capacity storage:
  // images (whole and partial), torques from velocities and from encoders, Advance with a new
  // eigenbasis after each image, the recorded history filling and replacing samples.
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"adaptation.history=\"recorded\"", "adaptation.record_max=5",
                                                        "adaptation.record_period=0.01"});
  ControllerModel model = MakeControllerModel(s);
  model.joint_period = 0.001;
  AdaptiveController c(model);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  std::vector<VectorNd> qs;
  std::vector<Eigen::VectorXd> xis;
  for (int k = 0; k < 50; ++k) {
    VectorNd q = s.task.q0;
    for (int i = 0; i < 3; ++i) q(i) += u(rng);
    qs.push_back(q);
    xis.push_back(ProjectFeatures(s.robot, s.features, s.camera.Theta(), q).xi);
  }
  VectorNd tau(3);
  Visibility partial;
  partial.set(0).set(1);
  const long before = g_allocations.load();
  for (int k = 0; k < 50; ++k) {
    c.OnImage(0.01 * k, qs[k], xis[k], k % 7 == 3 ? partial : Visibility().set());
    c.Torque(0.01 * k, qs[k], Eigen::Vector3d(0.1, 0.0, -0.1), &tau);
    c.TorqueFromEncoders(0.01 * k, qs[k], &tau);
    c.Advance(0.001);
    c.Record(0.01 * k + 0.005, qs[k], xis[k]);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(c.history().kept(), 1);
  EXPECT_TRUE(c.theta_hat().allFinite());
}

TEST(Simulate, SampleHistoryOfferAndAddDoNotAllocate) {
  // The controller owns a SampleHistory: after construction, offering and adding touch only
  // its fixed-capacity storage, through the fill, the replacements and the removal costs.
  const Scenario s = LoadScenarioPreset("thesis-sim2");
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<VectorNd> qs;
  std::vector<FeatureData<double>> fds;
  std::vector<Eigen::VectorXd> pxs;
  for (int k = 0; k < 300; ++k) {
    VectorNd q = s.task.q0;
    for (int i = 0; i < q.size(); ++i) q(i) += u(rng);
    RobotData<double> rd;
    ComputeKinematics(s.robot, q, &rd);
    FeatureData<double> fd;
    ComputeFeatures(s.features, rd, &fd);
    qs.push_back(q);
    fds.push_back(fd);
    pxs.push_back(ProjectFeatures(s.robot, s.features, s.camera.Theta(), q).xi);
  }
  SampleHistory h(40, s.features.p()), offline(10, s.features.p());
  HistoryChange c;
  int replaced = 0;
  const long before = g_allocations.load();
  for (std::size_t k = 0; k < qs.size(); ++k) {
    h.Offer(0.01 * k, qs[k], fds[k], pxs[k], &c);
    replaced += c.removed_id >= 0;
    if (k < 12) offline.Add(0.01 * k, qs[k], fds[k], pxs[k], &c);
  }
  const long allocations = g_allocations.load() - before;
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(h.kept(), 40);
  EXPECT_EQ(offline.kept(), 10);
  EXPECT_GT(replaced, 0);  // the replacement path ran
  EXPECT_EQ(h.Rank().rank, 11);
}

}  // namespace
}  // namespace uvs
