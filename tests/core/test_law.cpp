// The controller and adaptive law of spec §5-§7: finite-difference checks of the
// interaction matrix, the linearity W theta, the regressor Y, and the Lyapunov rate.
#include <random>

#include <gtest/gtest.h>

#include "core/law.hpp"

namespace uvs {
namespace {

constexpr double kFdStepQ = 1e-6;  // rad; central differences, error ~h^2 + eps/h
// Pixel derivatives are O(1e3) px/rad, so the central difference error is ~1e-6 px/rad.
constexpr double kFdTolPx = 1e-5;

struct LawCase {
  RobotModel robot;
  Features features;
  Vector12d theta;  // true camera, metric
  Eigen::Matrix2d Kp;
};

LawCase MakeLawCase() {
  LawCase s;
  EXPECT_TRUE(MakeRobotPreset("puma560-akb-3dof", &s.robot));
  s.features.points = {Vector3d(-0.0056, -0.0222, 0.0087), Vector3d(-0.0011, 0.0227, -0.0274),
                       Vector3d(0.0083, -0.0056, 0.0585), Vector3d(0.03, 0.01, 0.0)};
  Intrinsics k;
  k.au = 800;
  k.av = 900;
  k.u0 = 300;
  k.v0 = 400;
  Matrix3d R;
  const double phi = std::atan(0.09);
  R << 0, 1, 0, -std::sin(phi), 0, std::cos(phi), std::cos(phi), 0, std::sin(phi);
  s.theta = ThetaFromMatrix(ProjectionMatrix(k, R, Vector3d(-0.178, -0.094, 2.51)));
  s.Kp << 3e-5, 1e-5, 1e-5, 2e-5;
  return s;
}

VectorNd RandomQ(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  VectorNd q(3);
  q << 1.47 + u(rng), 0.04 + u(rng), 0.2 + u(rng);
  return q;
}

FeatureData<double> PointsAt(const LawCase& s, const VectorNd& q) {
  RobotData<double> rd;
  ComputeKinematics(s.robot, q, &rd);
  FeatureData<double> fd;
  ComputeFeatures(s.features, rd, &fd);
  return fd;
}

TEST(Law, InteractionMatrixAndDepthRateMatchFiniteDifferences) {
  const LawCase s = MakeLawCase();
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const VectorNd q = RandomQ(rng);
    VectorNd dq(3);
    dq << 0.3, -0.7, 1.1;
    const FeatureData<double> fd = PointsAt(s, q);
    const Image im = ProjectFeatures(s.robot, s.features, s.theta, q);
    const Image ip = ProjectFeatures(s.robot, s.features, s.theta, q + kFdStepQ * dq);
    const Image imm = ProjectFeatures(s.robot, s.features, s.theta, q - kFdStepQ * dq);
    for (int i = 0; i < s.features.p(); ++i) {
      const Vector2d xi = im.xi.segment<2>(2 * i);
      const Mat2N<double> D = InteractionMatrix(s.theta, xi, fd.J[i]);
      const Vector2d xidot = (ip.xi.segment<2>(2 * i) - imm.xi.segment<2>(2 * i)) / (2 * kFdStepQ);
      // z_i xi-dot_i = D_i q-dot (spec §5)
      EXPECT_LT((im.z(i) * xidot - D * dq).norm(), kFdTolPx * im.z(i)) << "point " << i;
      // z-dot_i = m3-bar^T J_i q-dot
      const double zdot = (ip.z(i) - imm.z(i)) / (2 * kFdStepQ);
      EXPECT_NEAR(zdot, s.theta.segment<3>(8).dot(fd.J[i] * dq), 1e-8);
    }
  }
}

TEST(Law, RegressorIsLinearInThetaForEveryTheta) {
  const LawCase s = MakeLawCase();
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const VectorNd q = RandomQ(rng);
    const FeatureData<double> fd = PointsAt(s, q);
    const Eigen::VectorXd xi = ProjectFeatures(s.robot, s.features, s.theta, q).xi;
    Eigen::VectorXd xi_d = xi;
    for (int i = 0; i < xi_d.size(); ++i) xi_d(i) += 40.0 * n(rng);
    const MatN12<double> W = Regressor(fd, xi, xi_d, s.Kp);
    Vector12d phi;
    for (int i = 0; i < 12; ++i) phi(i) = 100.0 * n(rng);
    VectorNd direct = VectorNd::Zero(3);
    for (int i = 0; i < fd.p; ++i) {
      const Vector2d x = xi.segment<2>(2 * i), xd = xi_d.segment<2>(2 * i);
      direct += fd.J[i].transpose() * AMatrix(phi, Vector2d(0.5 * (x + xd))) * s.Kp * (x - xd);
    }
    EXPECT_LT((W * phi - direct).norm(), 1e-12 * (1.0 + direct.norm())) << "trial " << trial;
    // Columns 3, 7, 11 (the translation column of M) do not enter the control.
    EXPECT_EQ(W.col(3).norm() + W.col(7).norm() + W.col(11).norm(), 0.0);
  }
}

TEST(Law, RegressorEqualsInteractionPlusHalfDepthTermForTrueTheta) {
  const LawCase s = MakeLawCase();
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const VectorNd q = RandomQ(rng), qd = RandomQ(rng);
    const FeatureData<double> fd = PointsAt(s, q);
    const Eigen::VectorXd xi = ProjectFeatures(s.robot, s.features, s.theta, q).xi;
    const Eigen::VectorXd xi_d = ProjectFeatures(s.robot, s.features, s.theta, qd).xi;
    VectorNd expected = VectorNd::Zero(3);
    for (int i = 0; i < fd.p; ++i) {
      const Vector2d x = xi.segment<2>(2 * i), dxi = x - xi_d.segment<2>(2 * i);
      const Mat2N<double> D = InteractionMatrix(s.theta, x, fd.J[i]);
      expected += (D.transpose() + 0.5 * fd.J[i].transpose() * s.theta.segment<3>(8) *
                                       dxi.transpose()) * s.Kp * dxi;
    }
    const VectorNd got = Regressor(fd, xi, xi_d, s.Kp) * s.theta;
    EXPECT_LT((got - expected).norm(), 1e-11 * (1.0 + expected.norm()));
  }
}

TEST(Law, ProjectionRegressorVanishesOnlyOnTheTrueLine) {
  const LawCase s = MakeLawCase();
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const VectorNd q = RandomQ(rng);
    const FeatureData<double> fd = PointsAt(s, q);
    const Eigen::VectorXd xi = ProjectFeatures(s.robot, s.features, s.theta, q).xi;
    for (int i = 0; i < fd.p; ++i) {
      const Mat2x12<double> Y = ProjectionRegressor(fd.x[i], Vector2d(xi.segment<2>(2 * i)));
      // Y theta = 0 up to rounding of pixel-sized products (|Y||theta| ~ 1e6).
      EXPECT_LT((Y * s.theta).norm(), 1e-9 * Y.norm() * s.theta.norm());
      EXPECT_LT((Y * (-7.5 * s.theta)).norm(), 1e-8 * Y.norm() * s.theta.norm());
      Vector12d other = s.theta;
      for (int k = 0; k < 12; ++k) other(k) += 1e-3 * s.theta.norm() * n(rng);
      // A perturbation of 1e-3 relative gives a residual of that order (times z ~ 2.5 m).
      EXPECT_GT((Y * other).norm(), 1e-6 * Y.norm() * s.theta.norm());
    }
  }
}

TEST(Law, TorqueAndAdaptationRate) {
  const LawCase s = MakeLawCase();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  const VectorNd q = RandomQ(rng);
  VectorNd dq(3);
  dq << 0.1, -0.2, 0.3;
  const FeatureData<double> fd = PointsAt(s, q);
  const Eigen::VectorXd xi = ProjectFeatures(s.robot, s.features, s.theta, q).xi;
  Eigen::VectorXd xi_d = xi.array() + 25.0;
  const MatN12<double> W = Regressor(fd, xi, xi_d, s.Kp);
  Vector12d th;
  for (int i = 0; i < 12; ++i) th(i) = n(rng);
  Matrix12d YtY = Matrix12d::Zero();
  for (int i = 0; i < fd.p; ++i) {
    const Mat2x12<double> Y = ProjectionRegressor(fd.x[i], Vector2d(xi.segment<2>(2 * i)));
    YtY += Y.transpose() * Y;
  }
  MatrixNd Kv = 2.0 * MatrixNd::Identity(3, 3);
  VectorNd G(3);
  G << 0.0, -30.0, 1.0;
  EXPECT_LT((ControlTorque(G, Kv, dq, W, th) - (G - Kv * dq - W * th)).norm(), 1e-14);
  const double K1 = 0.04, K2 = 1.2e-4;
  const Vector12d rate = ThetaHatRate(K1, K2, W, dq, Vector12d(YtY * th));
  EXPECT_LT((rate - (W.transpose() * dq / K1 - K2 * YtY * th)).norm(), 1e-12 * rate.norm());
  double Yth2 = 0.0;
  for (int i = 0; i < fd.p; ++i)
    Yth2 += (ProjectionRegressor(fd.x[i], Vector2d(xi.segment<2>(2 * i))) * th).squaredNorm();
  EXPECT_NEAR(LyapunovRateExpected(Kv, dq, K1, K2, YtY, th), -dq.dot(Kv * dq) - K1 * K2 * Yth2,
              1e-12 * (1.0 + K1 * K2 * Yth2));
}

TEST(Law, LyapunovFunctionTerms) {
  MatrixNd H = MatrixNd::Identity(2, 2) * 3.0;
  VectorNd dq(2);
  dq << 1.0, 2.0;
  Eigen::VectorXd z(1), dxi(2);
  z << 2.0;
  dxi << 3.0, 4.0;
  const Eigen::Matrix2d Kp = Eigen::Matrix2d::Identity() * 0.5;
  Vector12d th = Vector12d::Ones(), thh = Vector12d::Zero();
  // 1/2 * 3 * 5 + lambda * 1/2 * 2 * 0.5 * 25 + 1/2 * K1 * |lambda th|^2
  EXPECT_DOUBLE_EQ(LyapunovFunction(H, dq, z, dxi, Kp, 0.1, th, thh, 1.0), 7.5 + 12.5 + 0.6);
  EXPECT_DOUBLE_EQ(LyapunovFunction(H, dq, z, dxi, Kp, 0.1, th, thh, 2.0), 7.5 + 25.0 + 2.4);
}

TEST(Law, DesiredPoseFromPixels) {
  const LawCase s = MakeLawCase();
  VectorNd q_true(3);
  q_true << 1.5, -0.2, 0.4;
  const Eigen::VectorXd px = ProjectFeatures(s.robot, s.features, s.theta, q_true).xi;
  VectorNd q0(3);
  q0 << 1.4, -0.1, 0.3;
  const PoseFit fit = SolveDesiredPose(s.robot, s.features, s.theta, px, q0);
  EXPECT_LT(fit.residual_px, 1e-8);
  EXPECT_LT((fit.q - q_true).norm(), 1e-8);
  Eigen::VectorXd far = px;
  far(0) += 500.0;  // moves one point alone: no rigid motion does that
  EXPECT_GT(SolveDesiredPose(s.robot, s.features, s.theta, far, q0).residual_px, 1.0);
}

}  // namespace
}  // namespace uvs
