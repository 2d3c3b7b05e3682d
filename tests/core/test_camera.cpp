// Camera model, theta packing, comparisons up to scale and the decomposition of spec §10.
#include <random>

#include <gtest/gtest.h>

#include "core/camera.hpp"

namespace uvs {
namespace {

Matrix3d RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

Intrinsics ThesisIntrinsics() {
  Intrinsics k;
  k.au = 800;
  k.av = 900;
  k.u0 = 300;
  k.v0 = 400;
  return k;
}

TEST(Camera, ProjectionMatchesPinholeFormula) {
  std::mt19937_64 rng(1);
  const Intrinsics k = ThesisIntrinsics();
  const Matrix3d R = RandomRotation(rng);
  const Vector3d t(0.1, -0.2, 2.0);
  const Vector12d theta = ThetaFromMatrix(ProjectionMatrix(k, R, t));
  const Vector3d x(0.05, 0.02, -0.1);
  double z;
  Vector2d xi;
  Project(theta, x, &z, &xi);
  const Vector3d c = R * x + t;  // camera-frame point
  EXPECT_NEAR(z, c(2), 1e-14);
  EXPECT_NEAR(xi(0), k.au * c(0) / c(2) + k.u0, 1e-10);
  EXPECT_NEAR(xi(1), k.av * c(1) / c(2) + k.v0, 1e-10);
  EXPECT_EQ(MatrixFromTheta(theta), ProjectionMatrix(k, R, t));
  EXPECT_EQ(theta(3), MatrixFromTheta(theta)(0, 3));  // row-major packing
  EXPECT_EQ(theta(4), MatrixFromTheta(theta)(1, 0));
}

TEST(Camera, RotationChecks) {
  std::string why;
  Matrix3d thesis;  // the thesis's printed matrix, not orthonormal (spec §12)
  thesis << 0, 1, 0, 0.09, 0, 1, 1, 0, 0.09;
  EXPECT_FALSE(IsRotation(thesis, 1e-9, &why));
  EXPECT_NE(why.find("max|R^T R - I|"), std::string::npos);
  Matrix3d mirror = Matrix3d::Identity();
  mirror(2, 2) = -1;
  EXPECT_FALSE(IsRotation(mirror, 1e-9, &why));
  const Matrix3d Rn = NearestRotation(thesis);
  EXPECT_TRUE(IsRotation(Rn, 1e-12, &why)) << why;
  Matrix3d perm;
  perm << 0, 1, 0, 0, 0, 1, 1, 0, 0;  // the nearest rotation named in spec §12
  EXPECT_LT((Rn - perm).norm(), 0.1);
  std::mt19937_64 rng(2);
  const Matrix3d R = RandomRotation(rng);
  EXPECT_LT((NearestRotation(R) - R).norm(), 1e-14);
}

TEST(Camera, AngleAndRelativeErrorUpToScale) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  Vector12d theta;
  for (int i = 0; i < 12; ++i) theta(i) = n(rng);
  EXPECT_LT(ThetaAngle(-3.0 * theta, theta), 1e-15);  // rounding of the normalization
  EXPECT_NEAR(ThetaRelativeError(-3.0 * theta, theta), 0.0, 1e-15);
  // A tiny known angle: rotate theta by 1e-10 rad in a plane containing it.
  Vector12d w;
  for (int i = 0; i < 12; ++i) w(i) = n(rng);
  w -= w.dot(theta.normalized()) * theta.normalized();
  w.normalize();
  const double a = 1e-10;
  const Vector12d th = theta.norm() * (std::cos(a) * theta.normalized() + std::sin(a) * w);
  // Rounding in building th and normalizing is ~1e-16 per entry; acos(cos a) would be off
  // by ~1e-8 here.
  EXPECT_NEAR(ThetaAngle(5.0 * th, theta), a, 1e-14);
  EXPECT_NEAR(ThetaAngle(th, theta), ThetaAngle(theta, th), 1e-15);
  EXPECT_NEAR(ThetaRelativeError(2.0 * th, theta), std::sin(a), 1e-14);
}

TEST(Camera, DecompositionRecoversCameraFromAnyScale) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    Intrinsics k;
    k.au = 500 + 500 * std::abs(u(rng));
    k.av = 500 + 500 * std::abs(u(rng));
    k.u0 = 300 + 50 * u(rng);
    k.v0 = 250 + 50 * u(rng);
    k.skew = 2.0 * u(rng);
    const Matrix3d R = RandomRotation(rng);
    const Vector3d t(u(rng), u(rng), 3.0 + u(rng));
    const double lambda = (trial % 2 ? -1.0 : 1.0) * (0.01 + 100 * std::abs(u(rng)));
    const Vector12d theta = lambda * ThetaFromMatrix(ProjectionMatrix(k, R, t));
    // Points in front of the camera: base points whose camera depth is positive.
    std::vector<Vector3d> pts;
    for (int i = 0; i < 5; ++i) pts.push_back(R.transpose() * (Vector3d(u(rng), u(rng), 2.0) - t));
    const CameraDecomposition d = DecomposeTheta(theta, pts);
    ASSERT_TRUE(d.valid) << d.message;
    EXPECT_NEAR(d.K.au, k.au, 1e-9 * k.au);
    EXPECT_NEAR(d.K.av, k.av, 1e-9 * k.av);
    EXPECT_NEAR(d.K.u0, k.u0, 1e-9 * k.au);
    EXPECT_NEAR(d.K.v0, k.v0, 1e-9 * k.av);
    EXPECT_NEAR(d.K.skew, k.skew, 1e-9 * k.au);
    EXPECT_LT((d.R - R).norm(), 1e-11);
    EXPECT_LT((d.t - t).norm(), 1e-10);
  }
}

TEST(Camera, DecompositionSaysWhenNoCameraFits) {
  const Intrinsics k = ThesisIntrinsics();
  Matrix3d mirror = Matrix3d::Identity();
  mirror(0, 0) = -1;  // det -1: K times a reflection
  const Vector12d theta = ThetaFromMatrix(ProjectionMatrix(k, mirror, Vector3d(0, 0, 2)));
  const CameraDecomposition d = DecomposeTheta(theta);
  EXPECT_FALSE(d.valid);
  EXPECT_NE(d.message.find("det R = -1"), std::string::npos);
  Vector12d singular = Vector12d::Zero();
  singular(8) = 1.0;
  singular(11) = 2.0;
  EXPECT_FALSE(DecomposeTheta(singular).valid);
  EXPECT_FALSE(DecomposeTheta(Vector12d::Zero()).valid);
}

}  // namespace
}  // namespace uvs
