// Rank decisions on stacks of projection regressors (spec §8): Hartley normalization, a
// streaming QR that keeps only the 12 x 12 factor, and a direct coplanarity test.
#pragma once

#include <vector>

#include <Eigen/QR>

#include "core/law.hpp"

namespace uvs {

/// Points centred and scaled to mean norm sqrt(3), pixels to sqrt(2). With xbar' = T3 xbar and
/// xi' = T2 xi, M' = T2 M T3^-1 projects x' to xi'.
struct HartleyNormalization {
  Eigen::Matrix4d T3 = Eigen::Matrix4d::Identity();
  Eigen::Matrix3d T2 = Eigen::Matrix3d::Identity();
  double s2 = 1.0;  ///< pixel scale: a normalized pixel residual divided by s2 is in px
  Vector3d Point(const Vector3d& x) const { return (T3 * x.homogeneous()).head<3>(); }
  Vector2d Pixel(const Vector2d& xi) const { return (T2 * xi.homogeneous()).head<2>(); }
  Matrix34d Denormalize(const Matrix34d& Mn) const { return T2.inverse() * Mn * T3; }
};
HartleyNormalization MakeHartleyNormalization(const std::vector<Vector3d>& x,
                                              const std::vector<Vector2d>& xi);

/// Accumulates rows Y_j (spec §7) by a streaming Householder QR: memory 12 x 12 whatever the
/// number of rows; the singular values are those of the whole stack.
class StackAccumulator {
 public:
  StackAccumulator();
  void Add(const Vector3d& x, const Vector2d& xi);  ///< already normalized, if wanted
  /// Singular values (descending, 12; zeros for missing rows), and V when asked.
  Eigen::Matrix<double, 12, 1> SingularValues(Eigen::Matrix<double, 12, 12>* V = nullptr);
  int rows() const { return total_; }

 private:
  void Flush();
  static constexpr int kChunk = 2048;
  Eigen::Matrix<double, Eigen::Dynamic, 12> buf_;
  int rows_ = 0, total_ = 0;
};

/// Rank by the noise rule of spec §8: sigma_k counts when above noise_factor * sigma_12 and
/// above rel_tol * sigma_1; at most 11 (the null vector is theta).
int NoiseRank(const Eigen::Matrix<double, 12, 1>& sv, double noise_factor, double rel_tol);

/// sigma_min / sigma_max of the centred points (0: coplanar or fewer than 3 points).
double Planarity(const std::vector<Vector3d>& x);

}  // namespace uvs
