// The closed loop of spec §6-§7 and §11: plant (robot + true camera) and controller (sees
// measurements and theta-hat only), joined in ClosedLoopRhs and nowhere else (Drake style).
//
// State x = (q, q-dot, theta-hat) in R^{2n+12}. The right-hand side is templated on the
// scalar so that the CVODE Jacobian is the automatic derivative of this same function.
#pragma once

#include <Eigen/Cholesky>

#include "core/law.hpp"
#include "core/robot.hpp"

namespace uvs {

/// Deliberately wrong laws, for tests that show the Lyapunov check catching each
/// (spec §7 lists them). Never set outside tests.
enum class LawVariant {
  kCorrect,
  kNoHalfTerm,            ///< (a) the 1/2 z-dot term dropped from W
  kHalfTermFlipped,       ///< (b) its sign flipped
  kTorqueFromTrueTheta,   ///< (c) tau built from W theta (the true theta); theta-hat still adapts
  kAdaptationK1Doubled,   ///< (d) the adaptive law uses 2 K1
};

/// The robot and the true camera: they make the measurements.
struct Plant {
  const RobotModel* robot = nullptr;
  const Features* features = nullptr;
  Vector12d theta = Vector12d::Zero();  ///< true camera, metric (|m3-bar| = 1)
};

/// What the controller knows: its robot model, the feature offsets, the desired image, the
/// gains and the recorded history of Y. It never holds the true camera (except the test-only
/// variant kTorqueFromTrueTheta, which needs it to be wrong).
struct Controller {
  const RobotModel* robot = nullptr;
  const Features* features = nullptr;
  Eigen::VectorXd xi_d;                      ///< 2p desired pixels
  Gains gains;
  Matrix12d YtY_history = Matrix12d::Zero(); ///< sum over kept samples (spec §8)
  LawVariant variant = LawVariant::kCorrect;
  Vector12d theta_for_torque = Vector12d::Zero();  ///< only for kTorqueFromTrueTheta

  double BarWeight() const {
    return variant == LawVariant::kNoHalfTerm ? 1.0
           : variant == LawVariant::kHalfTermFlipped ? 1.5 : 0.5;
  }
  double K1Adaptation() const {
    return variant == LawVariant::kAdaptationK1Doubled ? 2.0 * gains.K1 : gains.K1;
  }
};

/// Terms the sampled-data controller holds between instants (spec §11).
struct HeldTerms {
  bool image = false;          ///< W and YtY come from the last camera instant
  MatN12<double> W;            ///< n x 12
  Matrix12d YtY = Matrix12d::Zero();  ///< current rows of that instant + history
  bool torque = false;         ///< the joint loop is sampled: tau and q-dot are held
  VectorNd tau;                ///< N m
  VectorNd dq;                 ///< the joint loop's velocity (exact or differenced)
};

/// Scratch of one evaluation; allocate once, reuse (no heap use inside the RHS).
template <class S> struct LoopWorkspace {
  RobotData<S> robot;
  FeatureData<S> features;
};

/// Everything the RHS computes that outputs also need.
template <class S> struct LoopTerms {
  VecN<S> tau;        ///< torque in force (N m)
  S Ytheta_sq = S(0); ///< |Y theta-hat|^2 with the Y in force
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

/// The controller's side of one evaluation: W, (Y^T Y) theta-hat, |Y theta-hat|^2 (with the Y
/// in force), the torque and the velocity the adaptation uses. Needs ComputeKinematics and
/// ComputeDynamics at q in ws->robot.
template <class S>
void ControlTerms(const Plant& plant, const Controller& ctrl, const HeldTerms& held,
                  const VecN<S>& dq, const Vec12<S>& theta_hat, LoopWorkspace<S>* ws,
                  MatN12<S>* W, Vec12<S>* YtY_theta, LoopTerms<S>* terms, VecN<S>* dq_adapt) {
  const RobotData<S>& rd = ws->robot;
  YtY_theta->setZero();
  terms->Ytheta_sq = S(0);
  if (held.image) {
    *W = held.W.template cast<S>();
    *YtY_theta = held.YtY.template cast<S>() * theta_hat;
    terms->Ytheta_sq = theta_hat.dot(*YtY_theta);
  } else {
    FeatureData<S>& fd = ws->features;
    ComputeFeatures(*plant.features, rd, &fd);
    Eigen::Matrix<S, 2 * kMaxPoints, 1> xi;
    TrueImage(plant, fd, &xi);
    // controller: from here on only the measured image, its own model and theta-hat
    *W = Regressor(fd, xi.head(2 * fd.p), ctrl.xi_d, ctrl.gains.Kp, ctrl.BarWeight());
    *YtY_theta = ctrl.YtY_history.template cast<S>() * theta_hat;
    terms->Ytheta_sq = theta_hat.dot(*YtY_theta);
    CurrentProjectionTerms(fd, xi.head(2 * fd.p), theta_hat, YtY_theta, &terms->Ytheta_sq);
  }
  if (held.torque) {
    terms->tau = held.tau.template cast<S>();
    *dq_adapt = held.dq.template cast<S>();
  } else {
    const Vec12<S> th = ctrl.variant == LawVariant::kTorqueFromTrueTheta
                            ? Vec12<S>(ctrl.theta_for_torque.template cast<S>())
                            : theta_hat;
    terms->tau = ControlTorque(rd.G, ctrl.gains.Kv, dq, *W, th);
    *dq_adapt = dq;
  }
}

/// x-dot = f(x) of the closed loop. Layout: x = [q (n), q-dot (n), theta-hat (12)].
///   plant:       H q-ddot = tau - C q-dot - G
///   controller:  tau = G - Kv q-dot - W theta-hat                        (spec §6)
///                theta-hat-dot = (1/K1) W^T q-dot - K2 (Y^T Y) theta-hat  (spec §7)
/// With `held.image`, W and Y^T Y are the held camera terms; with `held.torque`, tau and the
/// adaptation's q-dot are the held joint-loop values (spec §11).
template <class S>
void ClosedLoopRhs(const Plant& plant, const Controller& ctrl, const HeldTerms& held,
                   const S* x, S* xdot, LoopWorkspace<S>* ws, LoopTerms<S>* terms_out = nullptr) {
  const int n = plant.robot->n();
  const Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>> X(x, 2 * n + kThetaSize);
  const VecN<S> q = X.head(n), dq = X.segment(n, n);
  const Vec12<S> theta_hat = X.template tail<kThetaSize>();

  // Plant and controller share one robot model, so one kinematics evaluation at the true q
  // serves both: in continuous mode the controller's measured q is the true q.
  RobotData<S>& rd = ws->robot;
  ComputeKinematics(*plant.robot, q, &rd);
  ComputeDynamics(*plant.robot, &rd);
  MatN12<S> W(n, kThetaSize);
  Vec12<S> YtY_theta;
  LoopTerms<S> local;
  LoopTerms<S>& terms = terms_out ? *terms_out : local;
  VecN<S> dq_adapt(n);
  ControlTerms(plant, ctrl, held, dq, theta_hat, ws, &W, &YtY_theta, &terms, &dq_adapt);

  const VecN<S> Cdq = CoriolisTimesVelocity(*plant.robot, rd, dq);
  const Vec12<S> theta_rate =
      ThetaHatRate(ctrl.K1Adaptation(), ctrl.gains.K2, W, dq_adapt, YtY_theta);
  const VecN<S> ddq = rd.H.llt().solve(terms.tau - Cdq - rd.G);

  for (int i = 0; i < n; ++i) {
    xdot[i] = dq(i);
    xdot[n + i] = ddq(i);
  }
  for (int k = 0; k < kThetaSize; ++k) xdot[2 * n + k] = theta_rate(k);
}

/// The outputs of the loop at x without the dynamics solve: the torque in force and
/// |Y theta-hat|^2. Fills ws->robot (kinematics, H, G).
template <class S>
LoopTerms<S> ClosedLoopOutputs(const Plant& plant, const Controller& ctrl, const HeldTerms& held,
                               const S* x, LoopWorkspace<S>* ws) {
  const int n = plant.robot->n();
  const Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>> X(x, 2 * n + kThetaSize);
  const VecN<S> q = X.head(n), dq = X.segment(n, n);
  const Vec12<S> theta_hat = X.template tail<kThetaSize>();
  ComputeKinematics(*plant.robot, q, &ws->robot);
  ComputeDynamics(*plant.robot, &ws->robot);
  MatN12<S> W(n, kThetaSize);
  Vec12<S> YtY_theta;
  LoopTerms<S> terms;
  VecN<S> dq_adapt(n);
  ControlTerms(plant, ctrl, held, dq, theta_hat, ws, &W, &YtY_theta, &terms, &dq_adapt);
  return terms;
}

/// |Y theta-hat|^2 with the Y in force (held, or the current points + history), without the
/// dynamics: what V-dot expected needs.
template <class S>
S ProjectionResidualSq(const Plant& plant, const Controller& ctrl, const HeldTerms& held,
                       const S* x, LoopWorkspace<S>* ws) {
  const int n = plant.robot->n();
  const Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>> X(x, 2 * n + kThetaSize);
  const Vec12<S> theta_hat = X.template tail<kThetaSize>();
  if (held.image) return theta_hat.dot(held.YtY.template cast<S>() * theta_hat);
  ComputeKinematics(*plant.robot, VecN<S>(X.head(n)), &ws->robot);
  FeatureData<S>& fd = ws->features;
  ComputeFeatures(*plant.features, ws->robot, &fd);
  Eigen::Matrix<S, 2 * kMaxPoints, 1> xi;
  TrueImage(plant, fd, &xi);
  Vec12<S> YtY_theta = ctrl.YtY_history.template cast<S>() * theta_hat;
  S sq = theta_hat.dot(YtY_theta);
  CurrentProjectionTerms(fd, xi.head(2 * fd.p), theta_hat, &YtY_theta, &sq);
  return sq;
}

}  // namespace uvs
