// The controller and the adaptive law of spec §5-§7, templated on the scalar.
//
// Every formula appears once here; sim, identify, tune and verify call these functions.
// Notation (spec §4): theta = M row-major; P-bar (2x3) = theta[0:3], theta[4:7] as rows,
// m3-bar = theta[8:11]. Pixels in px, depths in m, torques in N m.
#pragma once

#include "core/features.hpp"
#include "core/types.hpp"

namespace uvs {

/// Gains of spec §6-§7. Kp (2x2, SPD or 0) in N m/px^2 scale, Kv (n x n SPD) in N m s/rad,
/// K1 > 0, K2 >= 0.
struct Gains {
  Eigen::Matrix2d Kp = Eigen::Matrix2d::Zero();
  MatrixNd Kv;
  double K1 = 1.0;
  double K2 = 0.0;
};

/// D_i = (P-bar - xi_i m3-bar^T) J_i  (2 x n), with z_i xi-dot_i = D_i q-dot (spec §5).
template <class S, class T>
Mat2N<S> InteractionMatrix(const Eigen::Matrix<T, 12, 1>& theta, const Vec2<S>& xi,
                           const Mat3N<S>& J) {
  Eigen::Matrix<S, 2, 3> A;
  for (int c = 0; c < 3; ++c) {
    A(0, c) = S(theta(c)) - xi(0) * S(theta(8 + c));
    A(1, c) = S(theta(4 + c)) - xi(1) * S(theta(8 + c));
  }
  return A * J;
}

/// A_i(phi) = P-bar^T - m3-bar xi-bar_i^T  (3 x 2), xi-bar = (xi + xi_d)/2 (spec §6).
template <class S, class T>
Eigen::Matrix<S, 3, 2> AMatrix(const Eigen::Matrix<T, 12, 1>& phi, const Vec2<S>& xi_bar) {
  Eigen::Matrix<S, 3, 2> A;
  for (int r = 0; r < 3; ++r) {
    A(r, 0) = S(phi(r)) - S(phi(8 + r)) * xi_bar(0);
    A(r, 1) = S(phi(4 + r)) - S(phi(8 + r)) * xi_bar(1);
  }
  return A;
}

/// B_i (3 x 12) with A_i(theta) Kp dxi_i = B_i theta for every theta (spec §6):
/// e = Kp dxi, s = xi-bar^T e; columns 0-2 = e1 I, 4-6 = e2 I, 8-10 = -s I, 3, 7, 11 zero.
template <class S>
Mat3x12<S> WBlock(const Eigen::Matrix2d& Kp, const Vec2<S>& dxi, const Vec2<S>& xi_bar) {
  const Vec2<S> e = Kp.cast<S>() * dxi;
  const S s = xi_bar.dot(e);
  Mat3x12<S> B = Mat3x12<S>::Zero();
  for (int r = 0; r < 3; ++r) {
    B(r, r) = e(0);
    B(r, 4 + r) = e(1);
    B(r, 8 + r) = -s;
  }
  return B;
}

/// W(q, xi) = sum_i J_i^T B_i  (n x 12), so that the image part of the torque is W theta-hat
/// (spec §6). xi, xi_d: 2p pixels (u1 v1 u2 v2 ...). J_i from ComputeFeatures.
/// `bar_weight` w sets xi-bar = w xi + (1 - w) xi_d; the law is w = 1/2. Other values exist
/// only so that tests can run deliberately wrong laws (w = 1 drops the 1/2 z-dot term,
/// w = 3/2 flips its sign) and show that the Lyapunov check catches them.
template <class S, class Derived1, class Derived2>
MatN12<S> Regressor(const FeatureData<S>& fd, const Eigen::MatrixBase<Derived1>& xi,
                    const Eigen::MatrixBase<Derived2>& xi_d, const Eigen::Matrix2d& Kp,
                    double bar_weight = 0.5) {
  const int n = fd.J[0].cols();
  MatN12<S> W(n, kThetaSize);
  W.setZero();
  for (int i = 0; i < fd.p; ++i) {
    const Vec2<S> x = xi.template segment<2>(2 * i).template cast<S>();
    const Vec2<S> xd = xi_d.template segment<2>(2 * i).template cast<S>();
    const Vec2<S> xbar = S(bar_weight) * x + S(1.0 - bar_weight) * xd;
    W.noalias() += fd.J[i].transpose() * WBlock<S>(Kp, Vec2<S>(x - xd), xbar);
  }
  return W;
}

/// Y_j = [[xbar^T, 0, -u xbar^T], [0, xbar^T, -v xbar^T]]  (2 x 12), Y_j theta = 0 exactly
/// for the true theta (spec §7). x: base point (m), xi: its measured pixel.
template <class S> Mat2x12<S> ProjectionRegressor(const Vec3<S>& x, const Vec2<S>& xi) {
  Mat2x12<S> Y = Mat2x12<S>::Zero();
  for (int c = 0; c < 4; ++c) {
    const S xb = c < 3 ? x(c) : S(1);
    Y(0, c) = xb;
    Y(1, 4 + c) = xb;
    Y(0, 8 + c) = -xi(0) * xb;
    Y(1, 8 + c) = -xi(1) * xb;
  }
  return Y;
}

/// (Y^T Y) theta-hat and |Y theta-hat|^2 over the current points (x_i, xi_i), without forming
/// Y: sum_i Y_i^T (Y_i theta-hat) (spec §7).
template <class S, class Derived>
void CurrentProjectionTerms(const FeatureData<S>& fd, const Eigen::MatrixBase<Derived>& xi,
                            const Vec12<S>& theta_hat, Vec12<S>* YtY_theta, S* Ytheta_sq) {
  for (int i = 0; i < fd.p; ++i) {
    const Mat2x12<S> Y = ProjectionRegressor<S>(fd.x[i], xi.template segment<2>(2 * i));
    const Vec2<S> r = Y * theta_hat;
    YtY_theta->noalias() += Y.transpose() * r;
    *Ytheta_sq += r.squaredNorm();
  }
}

/// tau = G(q) - Kv q-dot - W theta-hat  (n, N m; spec §6).
template <class S>
VecN<S> ControlTorque(const VecN<S>& G, const MatrixNd& Kv, const VecN<S>& dq,
                      const MatN12<S>& W, const Vec12<S>& theta_hat) {
  return G - Kv.cast<S>() * dq - W * theta_hat;
}

/// theta-hat-dot = (1/K1) W^T q-dot - K2 (Y^T Y) theta-hat  (12; spec §7). Takes the product
/// (Y^T Y) theta-hat, which callers form without building Y^T Y (CurrentProjectionTerms).
template <class S>
Vec12<S> ThetaHatRate(double K1, double K2, const MatN12<S>& W, const VecN<S>& dq,
                      const Vec12<S>& YtY_theta_hat) {
  return S(1.0 / K1) * (W.transpose() * dq) - S(K2) * YtY_theta_hat;
}

/// V_lambda = 1/2 qd^T H qd + 1/2 lambda sum_i z_i dxi_i^T Kp dxi_i + 1/2 K1 |lambda theta -
/// theta_hat|^2 (spec §7). z: true metric depths (p), dxi: xi - xi_d (2p).
double LyapunovFunction(const MatrixNd& H, const VectorNd& dq, const Eigen::VectorXd& z,
                        const Eigen::VectorXd& dxi, const Eigen::Matrix2d& Kp, double K1,
                        const Vector12d& theta, const Vector12d& theta_hat, double lambda = 1.0);

/// V_lambda from its parts: kinetic = 1/2 qd^T H qd, image = 1/2 sum_i z_i dxi_i^T Kp dxi_i
/// (lambda = 1), plus 1/2 K1 |lambda theta - theta_hat|^2 (spec §7). The one place V_lambda is
/// assembled: the simulator, verify's lambda scan and the certificate call it.
double LyapunovFromParts(double kinetic, double image, double K1, const Vector12d& theta,
                         const Vector12d& theta_hat, double lambda);

/// The image term alone, 1/2 sum_i z_i dxi_i^T Kp dxi_i (lambda = 1).
double ImageEnergy(const Eigen::VectorXd& z, const Eigen::VectorXd& dxi,
                   const Eigen::Matrix2d& Kp);

/// V-dot expected along continuous trajectories: -qd^T Kv qd - K1 K2 |Y theta-hat|^2, with
/// |Y theta-hat|^2 = theta-hat^T (Y^T Y) theta-hat (spec §7).
double LyapunovRateExpected(const MatrixNd& Kv, const VectorNd& dq, double K1, double K2,
                            const Matrix12d& YtY, const Vector12d& theta_hat);
/// The same from |Y theta-hat|^2 (Ytheta_sq) already formed with the Y in force.
double LyapunovRateExpected(const MatrixNd& Kv, const VectorNd& dq, double K1, double K2,
                            double Ytheta_sq);

}  // namespace uvs
