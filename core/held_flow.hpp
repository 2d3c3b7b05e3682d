// theta-hat's exact motion over one joint-loop interval of the sampled law (spec §11, §13 with a
// constant Gamma): W, Y^T Y and q-dot are held there, so theta-hat-dot is linear in theta-hat
// with constant coefficients and, in the law's eigenbasis, a set of scalar decays.
//
// AdaptiveController::Advance steps theta-hat with it; the simulator's torque-held sampled mode
// (sim/held_stepper.cpp) reads theta-hat and the Lyapunov quadrature's theta-hat part from it
// at any time inside the interval, so that the integrator only carries the plant.
#pragma once

#include "core/types.hpp"

namespace uvs {

/// theta-hat(s) = V c(s), s in [0, interval] (s), with in each mode k
///   c_k' = b_k - rho_k c_k,   c_k(s) = e^{-rho_k s} c_k(0) + phi_k(s) b_k,
///   phi_k(s) = (1 - e^{-rho_k s}) / rho_k   (s when rho_k = 0),
/// and the projection residual |Y theta-hat|^2 = theta-hat^T (Y^T Y) theta-hat = sum_k w_k c_k^2.
///   Scalar Gamma: V the orthonormal eigenvectors of M = (Y^T Y)_held, M v = l v; rho = K2 l,
///   w = l, c(0) = V^T theta-hat(0), b = V^T (W^T q-dot) / K1.
///   Constant Gamma = G / K1 (spec §13): M v = mu P v, V^T P V = I, P = K1 G^-1; rho = K1 K2 mu,
///   w = mu, c(0) = V^T P theta-hat(0), b = V^T (W^T q-dot).
struct HeldFlow {
  Matrix12d V = Matrix12d::Identity();
  Vector12d rho = Vector12d::Zero();  ///< 1/s
  Vector12d w = Vector12d::Zero();    ///< px^2 per unit c^2
  Vector12d c0 = Vector12d::Zero();
  Vector12d b = Vector12d::Zero();    ///< 1/s

  /// theta-hat(s) (12). The arithmetic of AdaptiveController::Advance(s) from theta-hat(0).
  Vector12d ThetaAt(double s) const;
  /// The integral over [0, s] of |Y theta-hat|^2 (px^2 s) in closed form:
  ///   sum_k w_k (c_k(0)^2 s A(x) + 2 c_k(0) b_k s^2 B(x) + b_k^2 s^3 C(x)),  x = rho_k s,
  ///   A = p1(2x), B = (p1(x) - p1(2x)) / x, C = (1 - 2 p1(x) + p1(2x)) / x^2,
  ///   p1(y) = (1 - e^{-y}) / y,
  /// each by its Taylor series where the closed form cancels (|x| <= 1/2).
  double ResidualIntegral(double s) const;
};

/// The three weights of ResidualIntegral for one mode (exposed for the tests).
void HeldFlowWeights(double x, double* A, double* B, double* C);

}  // namespace uvs
