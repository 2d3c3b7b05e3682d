// Batch identification on synthetic logs with known cameras: noise-free exactness, robustness
// to outliers, the reported standard deviations against the empirical spread, rank
// deficiency by name.
#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "identify/identify.hpp"

namespace uvs {
namespace {

struct Rig {
  RobotModel robot;
  Features features;
  Intrinsics K;
  Matrix3d R;
  Vector3d t;
  VectorNd q_nominal;
  Vector12d Theta() const { return ThetaFromMatrix(ProjectionMatrix(K, R, t)); }
};

// A camera 2.5 m from the tool at q_nominal, looking at it.
void LookAt(Rig* s, const Vector3d& from_dir) {
  RobotData<double> rd;
  ComputeKinematics(s->robot, s->q_nominal, &rd);
  const Vector3d target = rd.p_E;
  const Vector3d c = target + 2.5 * from_dir.normalized();
  const Vector3d z = (target - c).normalized();
  const Vector3d x = Vector3d(0, 0, 1).cross(z).normalized();
  const Vector3d y = z.cross(x);
  s->R.row(0) = x;
  s->R.row(1) = y;
  s->R.row(2) = z;
  s->t = -s->R * c;
}

Rig Akb() {
  Rig s;
  EXPECT_TRUE(MakeRobotPreset("puma560-akb-3dof", &s.robot));
  s.features.points = {Vector3d(-0.0056, -0.0222, 0.0087), Vector3d(-0.0011, 0.0227, -0.0274),
                       Vector3d(0.0083, -0.0056, 0.0585)};
  s.K = {800, 900, 300, 400, 0};
  s.q_nominal = Eigen::Vector3d(1.47, 0.04, 0.2);
  LookAt(&s, Vector3d(1.0, 0.3, 0.2));
  return s;
}

Rig Std() {
  Rig s;
  EXPECT_TRUE(MakeRobotPreset("puma560-std", &s.robot));
  s.features.points = {Vector3d(0.03, 0, 0.05), Vector3d(-0.02, 0.03, 0.05), Vector3d(0, -0.03, 0.08),
                       Vector3d(0.01, 0.01, 0.12)};
  s.K = {1200, 1150, 640, 480, 0};
  VectorNd q(6);
  q << 0.2, 0.5, -0.4, 0.3, 0.6, -0.2;
  s.q_nominal = q;
  LookAt(&s, Vector3d(0.8, -0.6, 0.3));
  return s;
}

struct Log {
  IdentificationData data;
  std::vector<int> corrupted;  // samples with a gross outlier
};

Log MakeLog(const Rig& s, int samples, std::uint64_t seed, double sigma = 0.0,
            double outlier_fraction = 0.0, double spread = 0.4) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  const Vector12d theta = s.Theta();
  Log log;
  while (log.data.size() < samples) {
    VectorNd q = s.q_nominal;
    for (int i = 0; i < q.size(); ++i) q(i) += spread * u(rng);
    const Image im = ProjectFeatures(s.robot, s.features, theta, q);
    if (im.z.minCoeff() < 0.5) continue;
    Eigen::VectorXd px = im.xi;
    for (int i = 0; i < px.size(); ++i) px(i) += sigma * g(rng);
    if (outlier_fraction > 0.0 && std::abs(u(rng)) < outlier_fraction) {
      const int point = static_cast<int>(std::abs(u(rng)) * s.features.p()) % s.features.p();
      const double mag = 30.0 + 30.0 * std::abs(u(rng));
      px(2 * point) += (u(rng) < 0 ? -1 : 1) * mag;
      px(2 * point + 1) += (u(rng) < 0 ? -1 : 1) * mag;
      log.corrupted.push_back(log.data.size());
    }
    log.data.t.push_back(0.01 * log.data.size());
    log.data.q.push_back(q);
    log.data.pixels.push_back(px);
  }
  return log;
}

IdentifyResult RunId(const Rig& s, const IdentificationData& d, IdentifyOptions o = {}) {
  IdentifyResult r;
  Identify(o, s.robot, s.features, d, s.Theta(), &r);
  return r;
}

class NoiseFree : public ::testing::TestWithParam<int> {};

TEST_P(NoiseFree, RecoversTheCameraExactly) {
  const Rig s = GetParam() == 0 ? Akb() : Std();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Log log = MakeLog(s, 40, seed);
    const IdentifyResult r = RunId(s, log.data);
    const IdentifySummary& m = r.summary;
    ASSERT_EQ(m.status, IdentifyStatus::kSuccess) << m.message;
    EXPECT_EQ(m.rank, 11);
    EXPECT_LT(m.angle_rad, 1e-8);
    EXPECT_NEAR(m.camera.K.au, s.K.au, 1e-6 * s.K.au);
    EXPECT_NEAR(m.camera.K.av, s.K.av, 1e-6 * s.K.av);
    EXPECT_NEAR(m.camera.K.u0, s.K.u0, 1e-6 * s.K.u0);
    EXPECT_NEAR(m.camera.K.v0, s.K.v0, 1e-6 * s.K.v0);
    EXPECT_LE(std::abs(m.camera.K.skew), 1e-6 * s.K.au);
    EXPECT_LT((m.camera.R - s.R).norm(), 1e-8);
    EXPECT_LT((m.camera.t - s.t).norm(), 1e-8);
    EXPECT_LT(m.rms_px, 1e-6);
    EXPECT_EQ(m.inliers, m.observations);
    // The normalization of spec §10: |m3bar| = 1, depths positive.
    EXPECT_NEAR(m.theta.segment<3>(8).norm(), 1.0, 1e-14);
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, NoiseFree, ::testing::Values(0, 1),
                         [](const auto& info) { return info.param == 0 ? "akb3" : "std6"; });

// A calibration motion: a 15 cm target on the tool, joints swept over +-0.8 rad. (The
// thesis's 6 cm feature triangle over +-0.4 rad leaves u0, v0 weakly observable:
// sigma(au) ~ 11 px with 60 samples at 0.5 px noise.)
Rig Calibration() {
  Rig s = Akb();
  s.features.points = {Vector3d(0.08, 0, 0), Vector3d(-0.04, 0.07, 0.02), Vector3d(-0.04, -0.07, 0.05),
                       Vector3d(0, 0, 0.15)};
  return s;
}

TEST(Identify, RobustToGrossOutliers) {
  const Rig s = Calibration();
  const Log log = MakeLog(s, 300, 11, 0.5, 0.05, 0.8);
  ASSERT_GE(log.corrupted.size(), 5u);
  const IdentifyResult r = RunId(s, log.data);
  const IdentifySummary& m = r.summary;
  ASSERT_EQ(m.status, IdentifyStatus::kSuccess) << m.message;
  std::cout << "robust: au " << m.camera.K.au << " av " << m.camera.K.av << " u0 " << m.camera.K.u0
            << " v0 " << m.camera.K.v0 << " skew " << m.camera.K.skew << "; relative error "
            << m.relative_error << " vs linear " << m.linear_relative_error << "\n";
  EXPECT_NEAR(m.camera.K.au, s.K.au, 0.01 * s.K.au);
  EXPECT_NEAR(m.camera.K.av, s.K.av, 0.01 * s.K.av);
  EXPECT_NEAR(m.camera.K.u0, s.K.u0, 0.01 * s.K.u0);
  EXPECT_NEAR(m.camera.K.v0, s.K.v0, 0.01 * s.K.v0);
  EXPECT_LE(std::abs(m.camera.K.skew), 1e-2 * s.K.au);
  EXPECT_LT(3.0 * m.relative_error, m.linear_relative_error)
      << "robust " << m.relative_error << " vs linear " << m.linear_relative_error;
  // Every corrupted sample is flagged, and (almost) nothing else.
  for (int j : log.corrupted)
    EXPECT_TRUE(std::find(m.outlier_samples.begin(), m.outlier_samples.end(), j) != m.outlier_samples.end())
        << "sample " << j;
  EXPECT_LE(m.outlier_samples.size(), log.corrupted.size() + 2);
  // Their robust weights are small; the inliers' are 1.
  for (const ObservationResidual& o : r.residuals)
    if (std::hypot(o.ru, o.rv) > 10.0) {
      EXPECT_LT(o.weight, 0.1);
    }
}

TEST(Identify, ReportedStandardDeviationMatchesTheSpreadOver200Runs) {
  const Rig s = Akb();
  std::vector<double> au;
  double reported = 0.0;
  for (int run = 0; run < 200; ++run) {
    const Log log = MakeLog(s, 60, 1000 + run, 0.5);
    const IdentifyResult r = RunId(s, log.data);
    ASSERT_EQ(r.summary.status, IdentifyStatus::kSuccess);
    au.push_back(r.summary.camera.K.au);
    reported += r.summary.intrinsics_std(0) / 200.0;
  }
  double mean = 0.0;
  for (double a : au) mean += a / au.size();
  double var = 0.0;
  for (double a : au) var += (a - mean) * (a - mean) / (au.size() - 1);
  const double empirical = std::sqrt(var);
  std::cout << "au: empirical std " << empirical << " px, reported " << reported << " px\n";
  // 200 runs estimate a standard deviation to about 5 % (1/sqrt(2 * 199)).
  EXPECT_NEAR(empirical / reported, 1.0, 0.2);
}

TEST(Identify, CoplanarPointsAreRankEightByName) {
  // A 1-joint turntable: every point moves in its own horizontal plane; with all points at
  // one height they are coplanar.
  Rig s = Akb();
  RobotModel table;
  table.name = "turntable";
  table.links.resize(1);
  table.links[0].mass = 1.0;
  table.links[0].inertia = Matrix3d::Identity() * 0.01;
  table.Finalize();
  s.robot = table;
  s.features.points = {Vector3d(0.2, 0, 0), Vector3d(0.3, 0.1, 0), Vector3d(0.25, -0.1, 0)};
  s.q_nominal = VectorNd::Zero(1);
  LookAt(&s, Vector3d(1.0, 0.4, 1.2));  // oblique: a camera parallel to the plane is affine-degenerate
  const Log log = MakeLog(s, 50, 4, 0.0, 0.0, 3.0);
  const IdentifyResult r = RunId(s, log.data);
  EXPECT_EQ(r.summary.status, IdentifyStatus::kNotIdentifiable);
  EXPECT_TRUE(r.summary.coplanar);
  EXPECT_EQ(r.summary.rank, 8);
  EXPECT_NE(r.summary.message.find("the points lie in a plane: theta is not identifiable, rank 8 of 11"),
            std::string::npos)
      << r.summary.message;
  IdentifyOptions o;
  o.allow_rank_deficient = true;
  const IdentifyResult forced = RunId(s, log.data, o);
  EXPECT_NE(forced.summary.status, IdentifyStatus::kNotIdentifiable);
  EXPECT_FALSE(forced.summary.warnings.empty());
}

TEST(Identify, FewerThanSixDistinctPoints) {
  const Rig s = Akb();
  Log log = MakeLog(s, 1, 5);
  log.data.t.push_back(1.0);
  log.data.q.push_back(log.data.q[0]);  // the same pose again: still 3 points
  log.data.pixels.push_back(log.data.pixels[0]);
  const IdentifyResult r = RunId(s, log.data);
  EXPECT_EQ(r.summary.status, IdentifyStatus::kNotIdentifiable);
  EXPECT_NE(r.summary.message.find("fewer than 6 distinct points"), std::string::npos);
}

// A servoing-like log: the joints converge from q_nominal + a to q_nominal along damped
// oscillations, sampled every 0.5 s for 80 s (161 samples, like `uvs simulate` of
// thesis-sim2 with output_period = 0.5). The poses cluster near the goal, so the stack is
// weakly conditioned (sigma_11/sigma_1 ~ 1e-2) yet identifiable: the case of issue 11.
IdentificationData MakePath(const Rig& s, std::uint64_t seed, double sigma = 0.5, int samples = 161) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = static_cast<int>(s.q_nominal.size());
  VectorNd a(n), w(n), phi(n);
  for (int i = 0; i < n; ++i) {
    a(i) = 0.25 * u(rng);
    w(i) = 0.3 + 0.2 * std::abs(u(rng));
    phi(i) = 3.0 * u(rng);
  }
  const Vector12d theta = s.Theta();
  IdentificationData d;
  for (int k = 0; k < samples; ++k) {
    const double t = 0.5 * k;
    VectorNd q = s.q_nominal;
    for (int i = 0; i < n; ++i) q(i) += a(i) * std::exp(-t / 20.0) * std::cos(w(i) * t + phi(i));
    Eigen::VectorXd px = ProjectFeatures(s.robot, s.features, theta, q).xi;
    for (int i = 0; i < px.size(); ++i) px(i) += sigma * g(rng);
    d.t.push_back(t);
    d.q.push_back(q);
    d.pixels.push_back(px);
  }
  return d;
}

Eigen::Matrix<double, 5, 1> IntrinsicsOf(const IdentifySummary& m) {
  Eigen::Matrix<double, 5, 1> v;
  v << m.camera.K.au, m.camera.K.av, m.camera.K.u0, m.camera.K.v0, m.camera.K.skew;
  return v;
}

bool Contains(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }

// The bad sample's observations (at most 3 of 483) are left out of the nonlinear stage, which
// moves the estimate from the clean fit by about sqrt(3 / 483) = 0.08 of the clean fit's
// standard deviation: the tolerance is 3 times that, a quarter of the standard deviation (the
// issue's a_u = 4.9 against 800 is hundreds of them).
constexpr double kStdFraction = 0.25;

void ExpectCameraNear(const IdentifySummary& m, const IdentifySummary& clean) {
  ASSERT_GT(clean.intrinsics_std(0), 0.0);
  const Eigen::Matrix<double, 5, 1> d = IntrinsicsOf(m) - IntrinsicsOf(clean);
  for (int k = 0; k < 5; ++k)
    EXPECT_LE(std::abs(d(k)), kStdFraction * clean.intrinsics_std(k))
        << "intrinsic " << k << ": " << IntrinsicsOf(m)(k) << " vs clean " << IntrinsicsOf(clean)(k)
        << " (std " << clean.intrinsics_std(k) << ")";
}

TEST(Identify, OneGrossPixelOutlierKeepsTheRankAndTheCamera) {
  const Rig s = Akb();
  IdentificationData d = MakePath(s, 2, 0.1);  // the plain DLT then says rank 1
  const IdentifyResult clean = RunId(s, d);
  ASSERT_EQ(clean.summary.status, IdentifyStatus::kSuccess) << clean.summary.message;
  ASSERT_EQ(clean.summary.rank, 11);
  ASSERT_LT(clean.summary.observability, 0.2);  // weakly conditioned, as in the issue (0.027)
  d.pixels[80](0) += 140.0;  // issue 11: one u1 from ~459.5 to 600
  const IdentifyResult r = RunId(s, d);
  const IdentifySummary& m = r.summary;
  ASSERT_EQ(m.status, IdentifyStatus::kSuccess) << m.message;
  EXPECT_EQ(m.rank, 11);
  EXPECT_EQ(m.excluded_samples, std::vector<int>{80});
  EXPECT_EQ(m.rank_samples, 160);
  EXPECT_EQ(m.outlier_samples, std::vector<int>{80});
  EXPECT_TRUE(m.pose_outlier_samples.empty());  // one point off: a pixel outlier, not the pose
  ExpectCameraNear(m, clean.summary);
  // The bad observation is left out of the nonlinear stage; its sample's other points are not.
  EXPECT_EQ(r.residuals[80 * 3].outlier, 1);
  EXPECT_TRUE(r.residuals[80 * 3].excluded);
  EXPECT_EQ(r.residuals[80 * 3 + 1].outlier, 0);
  EXPECT_FALSE(r.residuals[80 * 3 + 1].excluded);
  EXPECT_EQ(m.observations_used, 482);
}

TEST(Identify, WrongJointReadingIsAnOutlierSample) {
  const Rig s = Akb();
  IdentificationData d = MakePath(s, 10, 0.1);  // the plain DLT then says rank 9
  const IdentifyResult clean = RunId(s, d);
  ASSERT_EQ(clean.summary.status, IdentifyStatus::kSuccess) << clean.summary.message;
  d.q[80](1) = 0.0;  // issue 11: one q2 = 0 (here 0.036 rad off)
  const IdentifyResult r = RunId(s, d);
  const IdentifySummary& m = r.summary;
  ASSERT_EQ(m.status, IdentifyStatus::kSuccess) << m.message;
  EXPECT_EQ(m.rank, 11);
  EXPECT_EQ(m.pose_outlier_samples, std::vector<int>{80});
  EXPECT_TRUE(Contains(m.excluded_samples, 80));
  ExpectCameraNear(m, clean.summary);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(r.residuals[80 * 3 + i].outlier, 2);
  bool warned = false;
  for (const std::string& w : m.warnings) 
    warned = warned || (w.find("every point") != std::string::npos &&
                        w.find("sample 80 (t = 40 s)") != std::string::npos);
  EXPECT_TRUE(warned) << ::testing::PrintToString(m.warnings);
}

// Property over fixed seeds: 1-3 corrupted samples (a pixel 60-300 px off, or a joint reading
// 0.05-0.5 rad off) never change the rank decision of a log. Two thirds of the logs are
// identifiable paths, one third coplanar turntable motions (rank 8 whatever is corrupted).
TEST(Identify, CorruptedSamplesNeverFlipTheRankDecision) {
  const Rig akb = Akb();
  Rig table = akb;  // as in CoplanarPointsAreRankEightByName
  RobotModel turntable;
  turntable.name = "turntable";
  turntable.links.resize(1);
  turntable.links[0].mass = 1.0;
  turntable.links[0].inertia = Matrix3d::Identity() * 0.01;
  turntable.Finalize();
  table.robot = turntable;
  table.features.points = {Vector3d(0.2, 0, 0), Vector3d(0.3, 0.1, 0), Vector3d(0.25, -0.1, 0)};
  table.q_nominal = VectorNd::Zero(1);
  LookAt(&table, Vector3d(1.0, 0.4, 1.2));
  int flipped_without = 0;
  for (std::uint64_t seed = 100; seed < 120; ++seed) {
    const bool planar = seed % 3 == 0;
    const Rig& s = planar ? table : akb;
    IdentificationData d = planar ? MakeLog(s, 161, seed, 0.5, 0.0, 3.0).data : MakePath(s, seed);
    const IdentifySummary clean = RunId(s, d).summary;
    ASSERT_EQ(clean.status == IdentifyStatus::kNotIdentifiable, planar) << "seed " << seed << ": " << clean.message;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const int bad = 1 + static_cast<int>(rng() % 3);
    for (int b = 0; b < bad; ++b) {
      const int j = static_cast<int>(rng() % d.size());
      const double sign = u(rng) < 0.5 ? -1.0 : 1.0;
      if (u(rng) < 0.5) {
        d.pixels[j](static_cast<int>(rng() % d.pixels[j].size())) += sign * (60.0 + 240.0 * u(rng));
      } else {
        d.q[j](static_cast<int>(rng() % d.q[j].size())) += sign * (0.05 + 0.45 * u(rng));
      }
    }
    const IdentifySummary m = RunId(s, d).summary;
    EXPECT_EQ(m.status == IdentifyStatus::kNotIdentifiable, planar) << "seed " << seed << ": " << m.message;
    EXPECT_EQ(m.rank, clean.rank) << "seed " << seed;
    EXPECT_LE(m.excluded_samples.size(), static_cast<std::size_t>(bad) + 1) << "seed " << seed;
    IdentifyOptions plain;
    plain.robust_start = false;
    flipped_without += RunId(s, d, plain).summary.rank != clean.rank;
  }
  std::cout << "rank decisions flipped by the corruption without the robust start: " << flipped_without
            << " of 20\n";
}

TEST(Identify, OptionsAndSummaryDefaults) {
  IdentifyOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.loss_scale = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(IdentifySummary{}.status, IdentifyStatus::kNotRun);
  EXPECT_EQ(IdentifySummary{}.message, "not run");
}

}  // namespace
}  // namespace uvs
