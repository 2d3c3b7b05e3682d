// The closed loop of spec §6-§7 and §11: plant (robot + true camera) and controller (sees
// measurements and theta-hat only), joined in ClosedLoopRhs and nowhere else (Drake style).
// The controller's side is core/law_eval.hpp's EvaluateLaw (continuous) or EvaluateHeldLaw
// with the terms an AdaptiveController holds (sampled): one law for simulation and robot.
//
// State x = (q, q-dot, theta-hat) in R^{2n+12}, and with least squares (spec §13) P's upper
// triangle after it (row by row, 78 numbers: R^{2n+90}). The right-hand side is templated on the
// scalar so that the CVODE Jacobian is the automatic derivative of this same function.
#pragma once

#include <Eigen/Cholesky>

#include "core/law_eval.hpp"
#include "core/law_mutation.hpp"

namespace uvs {

/// The robot and the true camera: they make the measurements.
struct Plant {
  const RobotModel* robot = nullptr;
  const Features* features = nullptr;
  Vector12d theta = Vector12d::Zero();  ///< true camera, metric (|m3-bar| = 1)
};

/// The controller as the right-hand side sees it between two instants.
struct LoopController {
  const ControllerModel* model = nullptr;
  /// model->robot is the plant's robot: one kinematics evaluation at the true q serves both
  /// (the controller's measured q is the true q inside the integration).
  bool shares_plant_model = true;
  const Matrix12d* YtY_history = nullptr;  ///< continuous mode: the history's sum of Y^T Y
  const HeldImage* held_image = nullptr;   ///< sampled mode: the camera terms held
  bool torque_held = false;                ///< sampled joint loop: tau and q-dot held
  VectorNd tau_held, dq_held;
  LawUnderTest law;                        ///< kCorrect outside tests (continuous mode only)
};

/// Scratch of one evaluation; allocate once, reuse (no heap use inside the RHS).
template <class S> struct LoopWorkspace {
  LawWorkspace<S> plant;  ///< the plant's kinematics, dynamics and feature points at q
  LawWorkspace<S> ctrl;   ///< the controller model's, when it differs from the plant's
};

/// The plant's measurement: every point's pixel under the true camera (2p, u1 v1 ...).
template <class S>
void TrueImage(const Plant& plant, const FeatureData<S>& fd, Eigen::Matrix<S, 2 * kMaxPoints, 1>* xi) {
  for (int i = 0; i < fd.p; ++i) {
    S z;
    Vec2<S> xi_i;
    Project(plant.theta, fd.x[i], &z, &xi_i);
    xi->template segment<2>(2 * i) = xi_i;
  }
}

/// The controller's terms at (q, q-dot, theta-hat). Needs ComputeKinematics and
/// ComputeDynamics of the plant at q in ws->plant.robot.
/// P: the least-squares state (spec §13) or null.
template <class S>
void LoopLaw(const Plant& plant, const LoopController& c, const VecN<S>& q, const VecN<S>& dq,
             const Vec12<S>& theta_hat, LoopWorkspace<S>* ws, LawTerms<S>* terms,
             const Mat12<S>* P = nullptr) {
  if (c.held_image && c.torque_held) {
    // The joint loop holds tau and its q-dot: the adaptation runs on that q-dot.
    EvaluateHeldLaw(*c.model, *c.held_image, ws->plant.robot.G,
                    VecN<S>(c.dq_held.template cast<S>()), theta_hat, terms, P);
    terms->tau = c.tau_held.template cast<S>();
    return;
  }
  const LawWorkspace<S>* lw = &ws->plant;
  if (!c.shares_plant_model) {
    ComputeLawKinematics(*c.model, q, &ws->ctrl);
    lw = &ws->ctrl;
  }
  if (c.held_image) {
    EvaluateHeldLaw(*c.model, *c.held_image, lw->robot.G, dq, theta_hat, terms, P);
    return;
  }
  ComputeFeatures(*plant.features, ws->plant.robot, &ws->plant.features);
  Eigen::Matrix<S, 2 * kMaxPoints, 1> xi;
  TrueImage(plant, ws->plant.features, &xi);
  // controller: from here on only the measured image, its own model and theta-hat
  EvaluateLaw(*c.model, *lw, dq, xi, theta_hat, *c.YtY_history, terms, c.law, P);
}

/// The state's size: 2n + 12, and + 78 with least squares (spec §13).
inline int StateSize(const LoopController& c, int n) {
  return 2 * n + kThetaSize + (c.model->gamma.LeastSquares() ? kPTriangle : 0);
}

/// An upper bound (1/s) of the fastest rate of the held law's theta-hat decay (sampled mode,
/// spec §11): theta-hat-dot contains -Gamma K1 K2 (Y^T Y)_held theta-hat, linear with a matrix
/// constant between two camera instants. Scalar Gamma: K2 M, whose largest eigenvalue is at
/// most tr M. Gamma = G / K1 (spec §13): K2 G M, at most K2 |G|_F tr M; with least squares
/// Gamma(t) <= Gamma(0) (P only grows), so the same bound holds. Explicit steps longer than
/// about 3.3 over this rate are unstable (sim/integrate.cpp picks BDF there).
inline double HeldThetaDecayRateBound(const LoopController& c) {
  if (c.model->gamma.choice == GammaChoice::kScalar)
    return c.model->gains.K2 * c.held_image->YtY.trace();
  return c.model->gains.K2 * c.model->gamma.G.norm() * c.held_image->YtY.trace();
}

/// x-dot = f(x) of the closed loop. Layout: x = [q (n), q-dot (n), theta-hat (12), P (78,
/// least squares only)].
///   plant:       H q-ddot = tau - C q-dot - G
///   controller:  tau = G - Kv q-dot - W theta-hat                        (spec §6)
///                theta-hat-dot = Gamma (W^T q-dot - K1 K2 (Y^T Y) theta-hat)  (spec §7, §13)
///                P-dot = beta Y^T Y  (least squares, Gamma = P^-1)        (spec §13)
/// with the held terms of spec §11 in sampled mode.
template <class S>
void ClosedLoopRhs(const Plant& plant, const LoopController& c, const S* x, S* xdot,
                   LoopWorkspace<S>* ws, LawTerms<S>* terms_out = nullptr) {
  const int n = plant.robot->n();
  const Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>> X(x, 2 * n + kThetaSize);
  const VecN<S> q = X.head(n), dq = X.segment(n, n);
  const Vec12<S> theta_hat = X.template segment<kThetaSize>(2 * n);
  const bool ls = c.model->gamma.LeastSquares();
  Mat12<S> P;
  if (ls) UnpackP(x + 2 * n + kThetaSize, &P);

  RobotData<S>& rd = ws->plant.robot;
  ComputeKinematics(*plant.robot, q, &rd);
  ComputeDynamics(*plant.robot, &rd);
  LawTerms<S> local;
  LawTerms<S>& terms = terms_out ? *terms_out : local;
  LoopLaw(plant, c, q, dq, theta_hat, ws, &terms, ls ? &P : nullptr);

  const VecN<S> ddq = ForwardDynamics(*plant.robot, rd, dq, terms.tau);
  for (int i = 0; i < n; ++i) {
    xdot[i] = dq(i);
    xdot[n + i] = ddq(i);
  }
  for (int k = 0; k < kThetaSize; ++k) xdot[2 * n + k] = terms.theta_hat_rate(k);
  if (ls) PackP(Mat12<S>(S(c.model->gamma.beta) * terms.YtY), xdot + 2 * n + kThetaSize);
}

/// The controller's terms at x (torque in force, |Y theta-hat|^2) without the dynamics solve.
/// Fills ws->plant (kinematics, H, G).
template <class S>
LawTerms<S> ClosedLoopOutputs(const Plant& plant, const LoopController& c, const S* x,
                              LoopWorkspace<S>* ws) {
  const int n = plant.robot->n();
  const Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>> X(x, 2 * n + kThetaSize);
  const VecN<S> q = X.head(n), dq = X.segment(n, n);
  ComputeKinematics(*plant.robot, q, &ws->plant.robot);
  ComputeDynamics(*plant.robot, &ws->plant.robot);
  LawTerms<S> terms;
  const bool ls = c.model->gamma.LeastSquares();
  Mat12<S> P;
  if (ls) UnpackP(x + 2 * n + kThetaSize, &P);
  LoopLaw(plant, c, q, dq, Vec12<S>(X.template segment<kThetaSize>(2 * n)), ws, &terms, ls ? &P : nullptr);
  return terms;
}

/// |Y theta-hat|^2 with the Y in force (held, or the current points + history), without the
/// dynamics: what V-dot expected needs.
template <class S>
S LoopProjectionResidualSq(const Plant& plant, const LoopController& c, const S* x,
                           LoopWorkspace<S>* ws) {
  const int n = plant.robot->n();
  const Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>> X(x, 2 * n + kThetaSize);
  const Vec12<S> theta_hat = X.template segment<kThetaSize>(2 * n);
  if (c.held_image) return theta_hat.dot(c.held_image->YtY.template cast<S>() * theta_hat);
  const VecN<S> q = X.head(n);
  PositionFeatures(*plant.robot, *plant.features, q, &ws->plant.robot, &ws->plant.features);
  Eigen::Matrix<S, 2 * kMaxPoints, 1> xi;
  TrueImage(plant, ws->plant.features, &xi);
  const LawWorkspace<S>* lw = &ws->plant;
  if (!c.shares_plant_model) {
    PositionFeatures(c.model->robot, c.model->features, q, &ws->ctrl.robot, &ws->ctrl.features);
    lw = &ws->ctrl;
  }
  return ProjectionResidualSq(*lw, xi, theta_hat, *c.YtY_history);
}

}  // namespace uvs
