// uvs::AdaptiveController: the adaptive law of spec §6-§8 as an object a user steps in their
// own robot loop (ViSP's vpServo style), and the object the simulator's sampled mode steps too
// (spec §11), so simulation and robot run one implementation.
//
// A loop with a camera at T_s and a joint loop at T_j (encoders and torques in N m):
//
//   uvs::AdaptiveController ctrl(uvs::MakeControllerModel(scenario));  // or your own model
//   for (each joint tick at time t) {
//     if (a camera frame arrived) ctrl.OnImage(t_frame, q_at_frame, pixels);  // 2p px
//     ctrl.Torque(t, q, dq, &tau);   // send tau to the drives
//     ctrl.Advance(T_j);             // theta-hat over the tick, q-dot held
//   }
//
// After construction nothing here allocates (fixed capacities kMaxJoints, kMaxPoints and the
// history's record_max) and nothing throws: the step functions return a status.
#pragma once

#include <bitset>

#include "core/held_flow.hpp"
#include "core/history.hpp"
#include "core/law_eval.hpp"

namespace uvs {

enum class ControllerStatus {
  kOk,
  kNonFiniteInput,   ///< a NaN or inf in q, q-dot, pixels or dt: nothing was changed
  kNoVisiblePoint,   ///< OnImage with every point masked: the held terms were kept
};
const char* ToString(ControllerStatus s);  ///< "ok", "non_finite_input", "no_visible_point"

/// Which points a frame shows (bit i: point i + 1 detected).
using Visibility = std::bitset<kMaxPoints>;

class AdaptiveController {
 public:
  /// Throws std::invalid_argument naming the field when !model.IsValid(). With an offline
  /// history its samples enter the history here (the only step that may allocate).
  explicit AdaptiveController(const ControllerModel& model);

  /// A camera frame: q (n, rad) the joint angles at the instant the image shows, xi (2p, px)
  /// the measured pixels. Forms and holds W and Y^T Y (spec §11: current rows of this image +
  /// history). Points not visible contribute neither a block of W nor rows of Y: the law runs
  /// on the points seen (p_seen >= 1; with fewer than 3 points the image term alone does not
  /// fix the pose, the torque only pulls the seen ones). A partial frame is never offered to
  /// the recorded history (its samples are whole frames). With history = recorded, the first
  /// whole frame at or after each k record_period is offered (spec §8).
  ControllerStatus OnImage(double t, const Eigen::Ref<const Eigen::VectorXd>& q,
                           const Eigen::Ref<const Eigen::VectorXd>& xi,
                           const Visibility& visible = Visibility().set());

  /// The recording half of OnImage alone, for a loop whose W comes from EvaluateLaw with the
  /// current image (continuous simulation): offers (t, q, xi) when a record instant is due.
  ControllerStatus Record(double t, const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Ref<const Eigen::VectorXd>& xi);

  /// tau = G(q) - Kv q-dot - W theta-hat (n, N m; spec §6), G from the controller's model at
  /// the measured q, W the held one. Holds q-dot for Advance and ThetaHatRate.
  ControllerStatus Torque(double t, const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Ref<const Eigen::VectorXd>& dq, VectorNd* tau);
  /// The same with q-dot from encoder differences, (q - q_prev) / joint_period (0 at the first
  /// call after construction or Reset): the thesis's experimental setting.
  ControllerStatus TorqueFromEncoders(double t, const Eigen::Ref<const Eigen::VectorXd>& q,
                                      VectorNd* tau);

  /// theta-hat-dot = Gamma (W^T q-dot - K1 K2 (Y^T Y) theta-hat) (12; spec §7, §13) with the
  /// held terms, the q-dot of the last Torque call and, with least squares, Gamma = P^-1.
  Vector12d ThetaHatRate() const;

  /// theta-hat (and, with least squares, P) over dt (s) with W, Y^T Y and q-dot held: exact.
  /// Scalar Gamma: theta-hat' = a - K2 M theta-hat, a = (1/K1) W^T q-dot, M = Y^T Y, solved in
  /// M's eigenbasis, c_k(dt) = e^{-K2 l_k dt} c_k + b_k (1 - e^{-K2 l_k dt}) / (K2 l_k) (b_k dt
  /// when K2 l_k = 0): the arithmetic of the thesis's law, untouched.
  /// Any other Gamma (spec §13), P theta-hat' = w - kappa M theta-hat, w = W^T q-dot,
  /// kappa = K1 K2, P = Gamma^-1: solved in the generalized eigenbasis M v = mu P_b v,
  /// V^T P_b V = I (P_b = P when the basis was formed), theta-hat = V c. Constant Gamma:
  /// c_k' = b_k - kappa mu_k c_k, the same exponentials. Least squares: P-dot = beta M is exact,
  /// P(tau) = P_b + beta tau M with M held, so V still diagonalizes it, (1 + beta mu_k tau) c_k'
  /// = b_k - kappa mu_k c_k, and c_k - b_k/(kappa mu_k) scales by ((1 + beta mu_k tau1) /
  /// (1 + beta mu_k tau0))^(-kappa/beta): theta-hat and P are both exact over the tick, with
  /// Gamma varying inside it (not frozen). The basis is computed at the first Advance after M
  /// changed (a new image or history sample), so its cost is spread over the camera period.
  ControllerStatus Advance(double dt);

  /// The flow Advance follows from here on with the terms held now (core/held_flow.hpp):
  /// theta-hat at any time up to the next change of W, Y^T Y or q-dot, and the integral of
  /// |Y theta-hat|^2 over it, without stepping. False with least squares (P varies inside the
  /// tick: not that form). Computes the eigenbasis if the held M changed (the one cost).
  bool Flow(HeldFlow* flow);

  const Vector12d& theta_hat() const { return theta_hat_; }
  /// For a loop that integrates theta-hat itself (the simulator does, inside CVODE).
  void SetThetaHat(const Vector12d& theta_hat) { theta_hat_ = theta_hat; }
  /// P = Gamma^-1 (spec §13): K1 P1 for a constant Gamma, the state with least squares.
  const Matrix12d& P() const { return P_; }
  const HeldImage& held() const { return held_; }
  const VectorNd& held_dq() const { return dq_held_; }
  const SampleHistory& history() const { return history_; }
  /// What the last OnImage/Record did to the history (samples numbered as HistoryChange says).
  const HistoryChange& last_change() const { return change_; }
  /// The next record instant k record_period (recorded history), for loops that stop there.
  double next_record_time() const { return k_record_ * model_.record_period; }
  const ControllerModel& model() const { return model_; }
  /// Back to the state after construction: theta-hat(0), no image, the offline history only.
  void Reset();

 private:
  bool Finite(const Eigen::Ref<const Eigen::VectorXd>& v) const;
  void HoldImage(const Visibility& visible);  // W, current Y^T Y from ws_ and xi_
  void Offer(double t);                        // history candidate from ws_ and xi_
  void UpdateHeldYtY();
  void UpdateBasis();
  void AdvanceLeastSquares(double dt);

  ControllerModel model_;
  int n_, p_;
  SampleHistory history_;
  LawWorkspace<double> ws_;
  HeldImage held_;
  Matrix12d YtY_current_ = Matrix12d::Zero();
  HistoryChange change_;
  Eigen::VectorXd xi_;          // 2p, the frame being processed (sized once)
  VectorNd q_, dq_held_, q_prev_;
  bool have_q_prev_ = false;
  long k_record_ = 0;
  Vector12d theta_hat_;
  // Advance's eigenbasis of held_.YtY
  bool eig_valid_ = false;
  Matrix12d V_;
  Vector12d lambda_;
  // preconditioned Advance (spec §13): P, the P the basis was formed with, V^T P_b, time since
  Matrix12d P_ = Matrix12d::Identity(), P_basis_ = Matrix12d::Identity(), VtP_;
  double tau_basis_ = 0.0;
};

}  // namespace uvs
