// Two-stream identification (issue 18) on logs made here: a 1 kHz joint stream of a known
// smooth motion and 30 Hz images stamped `latency` after the pose they show, projected by the
// core functions (ProjectFeatures of the exact q(t - latency), not of an interpolant), with
// noise and dropped detections from fixed seeds.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "identify/two_stream.hpp"

namespace uvs {
namespace {

struct StreamRig {
  RobotModel robot;
  Features features;
  Intrinsics K{800, 900, 300, 400, 0};
  Matrix3d R;
  Vector3d t;
  Eigen::Vector3d q0{1.47, 0.04, 0.2};
  Vector12d Theta() const { return ThetaFromMatrix(ProjectionMatrix(K, R, t)); }
};

// The 3-DOF arm with three points, a camera 2.5 m away looking at the tool (as test_identify).
StreamRig StreamAkb() {
  StreamRig s;
  EXPECT_TRUE(MakeRobotPreset("puma560-akb-3dof", &s.robot));
  s.features.points = {Vector3d(-0.0056, -0.0222, 0.0087), Vector3d(-0.0011, 0.0227, -0.0274),
                       Vector3d(0.0083, -0.0056, 0.0585)};
  RobotData<double> rd;
  ComputeKinematics(s.robot, VectorNd(s.q0), &rd);
  const Vector3d c = rd.p_E + 2.5 * Vector3d(1.0, 0.3, 0.2).normalized();
  const Vector3d z = (rd.p_E - c).normalized();
  const Vector3d x = Vector3d(0, 0, 1).cross(z).normalized();
  s.R.row(0) = x;
  s.R.row(1) = z.cross(x);
  s.R.row(2) = z;
  s.t = -s.R * c;
  return s;
}

// q(t): a sine per joint, amplitudes amp (1, 0.8, 0.6) rad at rate x (0.9, 1.3, 1.7) rad/s:
// amp = 0.5, rate 1 moves the joints at up to 0.45 .. 0.5 rad/s.
Eigen::VectorXd Motion(const StreamRig& s, double t, double amp, double rate) {
  Eigen::VectorXd q = s.q0;
  const double a[3] = {1.0, 0.8, 0.6}, w[3] = {0.9, 1.3, 1.7}, phase[3] = {0.0, 1.1, 2.3};
  for (int i = 0; i < 3; ++i) q(i) += amp * a[i] * std::sin(rate * w[i] * t + phase[i]);
  return q;
}

struct Streams {
  JointStream joints;
  ImageStream images;
  int dropped = 0;
};

Streams MakeStreams(const StreamRig& s, double duration, double joint_rate, double camera_rate, double latency,
                    double sigma, double drop, double amp, double rate, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Streams st;
  for (int k = 0; k * (1.0 / joint_rate) <= duration + 1e-12; ++k) {
    const double t = k / joint_rate;
    st.joints.t.push_back(t);
    st.joints.q.push_back(Motion(s, t, amp, rate));
  }
  const Vector12d theta = s.Theta();
  for (int k = 0; k / camera_rate <= duration; ++k) {
    const double t = k / camera_rate;
    const Image im = ProjectFeatures(s.robot, s.features, theta, VectorNd(Motion(s, t - latency, amp, rate)));
    Eigen::VectorXd px = im.xi;
    for (int i = 0; i < s.features.p(); ++i) {
      px(2 * i) += sigma * g(rng);
      px(2 * i + 1) += sigma * g(rng);
      if (u(rng) < drop) {
        px.segment<2>(2 * i).setConstant(std::numeric_limits<double>::quiet_NaN());
        if (t >= latency) ++st.dropped;  // earlier images show the robot before the joint log starts
      }
    }
    st.images.t.push_back(t);
    st.images.pixels.push_back(px);
  }
  return st;
}

// Worst relative error of au, av, u0, v0.
double IntrinsicsError(const TwoStreamResult& r, const Intrinsics& K) {
  const Intrinsics& e = r.identification.summary.camera.K;
  return std::max({std::abs(e.au - K.au) / K.au, std::abs(e.av - K.av) / K.av, std::abs(e.u0 - K.u0) / K.u0,
                   std::abs(e.v0 - K.v0) / K.v0});
}

TwoStreamResult Identified(const TwoStreamOptions& o, const PointTrack& track, const Streams& st) {
  TwoStreamResult r;
  IdentifyTwoStream(o, track, st.images, std::nullopt, &r);
  return r;
}

TEST(TwoStream, LatencyIsRecoveredJointlyWithTheCamera) {
  const StreamRig s = StreamAkb();
  constexpr double kLatency = 0.043;  // s, between joint samples on purpose
  const Streams st = MakeStreams(s, 10.0, 1000.0, 30.0, kLatency, 0.5, 0.05, 0.5, 1.0, 7);
  const JointTrack track(s.robot, s.features, st.joints, Interpolation::kCubic);
  TwoStreamOptions o;
  o.latency_mode = LatencyMode::kEstimate;
  const TwoStreamResult est = Identified(o, track, st);
  ASSERT_EQ(est.identification.summary.status, IdentifyStatus::kSuccess) << est.identification.summary.message;
  ASSERT_TRUE(est.summary.latency_s.has_value()) << (est.summary.warnings.empty() ? "" : est.summary.warnings[0]);
  // Issue 18's requirement: within 2 ms.
  EXPECT_NEAR(*est.summary.latency_s, kLatency, 2e-3);
  ASSERT_TRUE(est.summary.latency_std_s.has_value());
  // The reported std dev is consistent with the error (a 5-sigma bound, and not absurdly loose).
  EXPECT_LT(std::abs(*est.summary.latency_s - kLatency), 5.0 * *est.summary.latency_std_s + 1e-5);
  EXPECT_LT(*est.summary.latency_std_s, 1e-3);
  // Dropped detections are missing observations, nothing else.
  EXPECT_EQ(est.summary.detections_missing, st.dropped);
  EXPECT_GT(st.dropped, 0);

  TwoStreamOptions truth_o;
  truth_o.latency_s = kLatency;
  const TwoStreamResult at_truth = Identified(truth_o, track, st);
  ASSERT_EQ(at_truth.identification.summary.status, IdentifyStatus::kSuccess);
  const double e_truth = IntrinsicsError(at_truth, s.K), e_est = IntrinsicsError(est, s.K);
  EXPECT_LE(e_est, 2.0 * e_truth) << "estimated latency " << e_est << ", true latency " << e_truth;

  TwoStreamOptions zero_o;  // latency 0 forced: a clearly worse fit
  const TwoStreamResult at_zero = Identified(zero_o, track, st);
  const double e_zero = IntrinsicsError(at_zero, s.K);
  EXPECT_GT(e_zero, 10.0 * e_truth) << e_zero << " vs " << e_truth;
  EXPECT_GT(at_zero.summary.rms_px, 3.0 * at_truth.summary.rms_px);
  ASSERT_TRUE(est.summary.rms_at_zero_px.has_value());
  EXPECT_NEAR(*est.summary.rms_at_zero_px, at_zero.summary.rms_px, 1e-6 * at_zero.summary.rms_px);
}

TEST(TwoStream, CubicInterpolationBeatsLinearOnFastMotion) {
  const StreamRig s = StreamAkb();
  // 100 Hz joints, up to about 3 rad/s, no noise: only the interpolation errs.
  const Streams st = MakeStreams(s, 4.0, 100.0, 30.0, 0.0337, 0.0, 0.0, 0.3, 8.0, 3);
  TwoStreamOptions o;
  o.latency_s = 0.0337;
  const JointTrack cubic(s.robot, s.features, st.joints, Interpolation::kCubic);
  const JointTrack linear(s.robot, s.features, st.joints, Interpolation::kLinear);
  const TwoStreamResult rc = Identified(o, cubic, st), rl = Identified(o, linear, st);
  ASSERT_EQ(rc.identification.summary.status, IdentifyStatus::kSuccess);
  ASSERT_EQ(rl.identification.summary.status, IdentifyStatus::kSuccess);
  EXPECT_LT(rc.summary.rms_px, 0.2 * rl.summary.rms_px) << rc.summary.rms_px << " vs " << rl.summary.rms_px;
  EXPECT_LT(IntrinsicsError(rc, s.K), IntrinsicsError(rl, s.K));
}

TEST(TwoStream, InterpolatorsAreExactWhereTheyShouldBe) {
  // Cubic Hermite with parabola slopes reproduces a quadratic on an uneven grid; linear a line.
  std::vector<double> t = {0.0, 0.1, 0.25, 0.3, 0.5, 0.8};
  std::vector<Eigen::VectorXd> y;
  for (double x : t) y.push_back(Eigen::VectorXd::Constant(1, 2.0 + 3.0 * x - 4.0 * x * x));
  const StreamInterpolator c(t, y, Interpolation::kCubic);
  for (double s : {0.0, 0.05, 0.2, 0.31, 0.77, 0.8}) {
    Eigen::VectorXd v, dv;
    c.Evaluate(c.Interval(s), s, &v, &dv);
    EXPECT_NEAR(v(0), 2.0 + 3.0 * s - 4.0 * s * s, 1e-12) << s;
    EXPECT_NEAR(dv(0), 3.0 - 8.0 * s, 1e-11) << s;
  }
  EXPECT_EQ(c.Interval(-0.01), -1);
  EXPECT_EQ(c.Interval(0.81), -1);
  // Slerp: constant angular velocity, the short way round even when a sign flips.
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.2, Vector3d::UnitZ()));
  Eigen::Quaterniond b(Eigen::AngleAxisd(0.6, Vector3d::UnitZ()));
  b.coeffs() = -b.coeffs();
  const OrientationInterpolator oi({0.0, 1.0}, {a, b});
  Eigen::Matrix3d R;
  Eigen::Vector3d w;
  oi.Evaluate(0, 0.5, &R, &w);
  EXPECT_LT((R - Eigen::AngleAxisd(0.4, Vector3d::UnitZ()).toRotationMatrix()).norm(), 1e-12);
  EXPECT_LT((w - Vector3d(0, 0, 0.4)).norm(), 1e-12);
}

TEST(TwoStream, PosesGiveTheSameCameraAsJoints) {
  const StreamRig s = StreamAkb();
  const Streams st = MakeStreams(s, 6.0, 1000.0, 25.0, 0.0, 0.0, 0.0, 0.5, 1.0, 5);  // images on joint samples
  PoseStream ps;
  for (std::size_t k = 0; k < st.joints.t.size(); ++k) {
    RobotData<double> rd;
    ComputeKinematics(s.robot, VectorNd(st.joints.q[k]), &rd);
    ps.t.push_back(st.joints.t[k]);
    ps.position.push_back(rd.p_E);
    ps.orientation.emplace_back(rd.R_E);
  }
  TwoStreamOptions o;
  const JointTrack jt(s.robot, s.features, st.joints, Interpolation::kCubic);
  const PoseTrack pt(s.features, ps, Interpolation::kCubic);
  const TwoStreamResult rj = Identified(o, jt, st), rp = Identified(o, pt, st);
  ASSERT_EQ(rj.identification.summary.status, IdentifyStatus::kSuccess);
  ASSERT_EQ(rp.identification.summary.status, IdentifyStatus::kSuccess);
  const Vector12d& a = rj.identification.summary.theta;
  const Vector12d& b = rp.identification.summary.theta;
  EXPECT_LT((a - b).norm() / a.norm(), 1e-9);
  EXPECT_LT(IntrinsicsError(rp, s.K), 1e-9);
  // The pose track's velocity is the joint track's (v + w x R r against J q-dot).
  std::vector<Vector3d> xj, dxj, xp, dxp;
  jt.Evaluate(2.3456, &xj, &dxj);
  pt.Evaluate(2.3456, &xp, &dxp);
  for (int i = 0; i < 3; ++i) {
    // Between samples the two interpolants differ (FK of cubic q against cubic p and slerp R):
    // O(h^2) in position, O(h) in velocity (slerp's angular velocity is constant per interval).
    EXPECT_LT((xj[i] - xp[i]).norm(), 1e-7);
    EXPECT_LT((dxj[i] - dxp[i]).norm(), 1e-3 * dxj[i].norm());
  }
}

TEST(TwoStream, FlatCostInTheLatencyIsNotIdentifiableButThetaIs) {
  // The arm rests at 12 poses; between rests a 50 ms move. Images only well inside the rests:
  // any latency in 0..0.3 s sees the same pose.
  const StreamRig s = StreamAkb();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  std::vector<Eigen::VectorXd> rest;
  for (int k = 0; k < 12; ++k) rest.push_back(s.q0 + Eigen::Vector3d(u(rng), u(rng), u(rng)));
  Streams st;
  const Vector12d theta = s.Theta();
  for (int m = 0; m <= 12000; ++m) {
    const double t = m * 1e-3;
    const int k = std::min(11, static_cast<int>(t));
    const double f = std::clamp((t - k - 0.95) / 0.05, 0.0, 1.0);
    st.joints.t.push_back(t);
    st.joints.q.push_back(k + 1 < 12 ? Eigen::VectorXd((1 - f) * rest[k] + f * rest[k + 1]) : rest[k]);
  }
  for (int k = 0; k < 12; ++k)
    for (double dt = 0.36; dt < 0.9; dt += 0.1) {
      st.images.t.push_back(k + dt);
      st.images.pixels.push_back(ProjectFeatures(s.robot, s.features, theta, VectorNd(rest[k])).xi);
    }
  const JointTrack track(s.robot, s.features, st.joints, Interpolation::kCubic);
  TwoStreamOptions o;
  o.latency_mode = LatencyMode::kEstimate;
  const TwoStreamResult r = Identified(o, track, st);
  EXPECT_FALSE(r.summary.latency_s.has_value());
  ASSERT_FALSE(r.summary.warnings.empty());
  EXPECT_NE(r.summary.warnings[0].find("not identifiable"), std::string::npos) << r.summary.warnings[0];
  EXPECT_EQ(r.identification.summary.status, IdentifyStatus::kSuccess) << r.identification.summary.message;
  EXPECT_LT(IntrinsicsError(r, s.K), 1e-8);
}

TEST(TwoStream, ImagesOutsideTheSpanOrInAGapAreSkippedAndCounted) {
  const StreamRig s = StreamAkb();
  Streams st = MakeStreams(s, 5.0, 1000.0, 30.0, 0.0, 0.0, 0.0, 0.5, 1.0, 2);
  // A 0.19 s hole in the joint stream (2.005 .. 2.195 s), and image stamps after its end.
  JointStream holed;
  for (std::size_t k = 0; k < st.joints.t.size(); ++k)
    if (st.joints.t[k] <= 2.005 + 1e-9 || st.joints.t[k] >= 2.195 - 1e-9) {
      holed.t.push_back(st.joints.t[k]);
      holed.q.push_back(st.joints.q[k]);
    }
  st.images.t.push_back(6.0);
  st.images.pixels.push_back(st.images.pixels.back());
  st.images.t.push_back(6.5);
  st.images.pixels.push_back(Eigen::VectorXd::Constant(6, std::numeric_limits<double>::quiet_NaN()));
  const JointTrack track(s.robot, s.features, holed, Interpolation::kCubic);
  const TwoStreamResult r = Identified(TwoStreamOptions{}, track, st);
  EXPECT_NEAR(r.summary.max_gap_s, 5e-3, 1e-9);  // 5 x the median period
  EXPECT_EQ(r.summary.skipped_gap, 5);           // images at 2.005 < t < 2.195 (30 Hz): 61/30 .. 65/30
  EXPECT_EQ(r.summary.skipped_outside, 2);       // t = 6.0, 6.5
  EXPECT_EQ(r.summary.images_used, r.summary.images - 7);
  EXPECT_EQ(r.identification.summary.status, IdentifyStatus::kSuccess);
}

}  // namespace
}  // namespace uvs
