#include "core/rank.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace uvs {

HartleyNormalization MakeHartleyNormalization(const std::vector<Vector3d>& x,
                                              const std::vector<Vector2d>& xi) {
  HartleyNormalization n;
  if (x.empty()) return n;
  Vector3d c3 = Vector3d::Zero();
  Vector2d c2 = Vector2d::Zero();
  for (const Vector3d& p : x) c3 += p;
  for (const Vector2d& p : xi) c2 += p;
  c3 /= x.size();
  c2 /= xi.size();
  double d3 = 0.0, d2 = 0.0;
  for (const Vector3d& p : x) d3 += (p - c3).norm();
  for (const Vector2d& p : xi) d2 += (p - c2).norm();
  d3 /= x.size();
  d2 /= xi.size();
  const double s3 = d3 > 0 ? std::sqrt(3.0) / d3 : 1.0;
  n.s2 = d2 > 0 ? std::sqrt(2.0) / d2 : 1.0;
  n.T3.topLeftCorner<3, 3>() *= s3;
  n.T3.topRightCorner<3, 1>() = -s3 * c3;
  n.T2.topLeftCorner<2, 2>() *= n.s2;
  n.T2.topRightCorner<2, 1>() = -n.s2 * c2;
  return n;
}

StackAccumulator::StackAccumulator() : buf_(12 + 2 * kChunk, 12) {}

void StackAccumulator::Flush() {
  if (rows_ <= 12) return;
  Eigen::HouseholderQR<Eigen::Matrix<double, Eigen::Dynamic, 12>> qr(buf_.topRows(rows_));
  const Eigen::Matrix<double, 12, 12> R = qr.matrixQR().topRows<12>().triangularView<Eigen::Upper>();
  buf_.topRows<12>() = R;
  rows_ = 12;
}

void StackAccumulator::Add(const Vector3d& x, const Vector2d& xi) {
  if (rows_ + 2 > buf_.rows()) Flush();
  buf_.middleRows<2>(rows_) = ProjectionRegressor<double>(x, xi);
  rows_ += 2;
  total_ += 2;
}

Eigen::Matrix<double, 12, 1> StackAccumulator::SingularValues(Eigen::Matrix<double, 12, 12>* V) {
  Eigen::Matrix<double, Eigen::Dynamic, 12> R = buf_.topRows(std::max(rows_, 12));
  if (rows_ < 12) R.bottomRows(12 - rows_).setZero();
  Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, 12>> svd(R, V ? Eigen::ComputeFullV : 0);
  if (V) *V = svd.matrixV();
  return svd.singularValues();
}

int NoiseRank(const Eigen::Matrix<double, 12, 1>& sv, double noise_factor, double rel_tol) {
  const double floor = std::max(noise_factor * sv(11), rel_tol * sv(0));
  int r = 0;
  for (int k = 0; k < 11; ++k) r += sv(k) > floor;
  return r;
}

double Planarity(const std::vector<Vector3d>& x) {
  if (x.size() < 3) return 0.0;
  Vector3d c = Vector3d::Zero();
  for (const Vector3d& p : x) c += p;
  c /= x.size();
  Matrix3d S = Matrix3d::Zero();
  for (const Vector3d& p : x) S.noalias() += (p - c) * (p - c).transpose();
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Matrix3d>(S).eigenvalues();
  return ev(2) > 0 ? std::sqrt(std::max(0.0, ev(0)) / ev(2)) : 0.0;
}

}  // namespace uvs
