#include "core/controller.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace uvs {

bool ControllerModel::IsValid(std::string* why) const {
  auto fail = [why](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  std::string r;
  if (!ValidateRobotModel(robot, &r)) return fail("robot: " + r);
  const int n = robot.n(), p = features.p();
  if (p < 3 || p > kMaxPoints)
    return fail("features: 3 to " + std::to_string(kMaxPoints) + " points, found " + std::to_string(p));
  for (const Vector3d& r_i : features.points)
    if (!r_i.allFinite()) return fail("features: a non-finite offset");
  if (xi_d.size() != 2 * p)
    return fail("xi_d: 2p = " + std::to_string(2 * p) + " pixels, found " + std::to_string(xi_d.size()));
  if (!xi_d.allFinite()) return fail("xi_d: non-finite pixels");
  if (gains.Kv.rows() != n || gains.Kv.cols() != n)
    return fail("gains.Kv: " + std::to_string(n) + " x " + std::to_string(n) + ", found " +
                std::to_string(gains.Kv.rows()) + " x " + std::to_string(gains.Kv.cols()));
  if (!gains.Kv.allFinite() || !gains.Kp.allFinite()) return fail("gains: non-finite Kp or Kv");
  if (!(gains.K1 > 0) || !std::isfinite(gains.K1)) return fail("gains.K1: > 0 and finite");
  if (!(gains.K2 >= 0) || !std::isfinite(gains.K2)) return fail("gains.K2: >= 0 and finite");
  if (!theta_hat0.allFinite()) return fail("theta_hat0: non-finite");
  if (history == HistoryMode::kRecorded) {
    if (!(record_period > 0) || !std::isfinite(record_period)) return fail("record_period: > 0");
    if (record_max < 1 || record_max > kRecordMaxLimit)
      return fail("record_max: 1 to " + std::to_string(kRecordMaxLimit));
  }
  if (history == HistoryMode::kOffline) {
    if (offline_samples.empty()) return fail("offline_samples: at least one sample");
    for (std::size_t k = 0; k < offline_samples.size(); ++k) {
      const ImageSample& smp = offline_samples[k];
      if (smp.q.size() != n || smp.pixels.size() != 2 * p || !smp.q.allFinite() || !smp.pixels.allFinite())
        return fail("offline_samples[" + std::to_string(k + 1) + "]: " + std::to_string(n) +
                    " finite joint angles and " + std::to_string(2 * p) + " finite pixels");
    }
  }
  if (!(joint_period >= 0) || !std::isfinite(joint_period)) return fail("joint_period: >= 0");
  if (!gamma.G.allFinite() || !gamma.P1.allFinite()) return fail("gamma: non-finite G or P1");
  const double gs = gamma.G.cwiseAbs().maxCoeff();
  if ((gamma.G - gamma.G.transpose()).cwiseAbs().maxCoeff() > 1e-12 * gs)
    return fail("gamma.G: symmetric");
  if (gamma.G.llt().info() != Eigen::Success) return fail("gamma.G: positive definite");
  // P1 = G^-1 to round-off times cond G (1e6 for information with eps = 1e-6)
  if ((gamma.G * gamma.P1 - Matrix12d::Identity()).cwiseAbs().maxCoeff() > 1e-6)
    return fail("gamma.P1: G^-1 (FinishAdaptationGain forms it)");
  if (gamma.choice == GammaChoice::kInformation && history != HistoryMode::kOffline)
    return fail("gamma: information needs history = offline");
  if (!(gamma.beta >= 0) || !std::isfinite(gamma.beta)) return fail("gamma.beta: >= 0 and finite");
  if (gamma.beta > 0 && !(gains.K1 * gains.K2 > 0.5 * gamma.beta))
    return fail("gamma.beta: K1 K2 > beta / 2 (least squares)");
  return true;
}

Matrix12d OfflineInformation(const ControllerModel& m) {
  Matrix12d A = Matrix12d::Zero();
  LawWorkspace<double> ws;
  for (const ImageSample& smp : m.offline_samples) {
    PositionFeatures(m.robot, m.features, smp.q, &ws.robot, &ws.features);
    AddCurrentYtY(ws.features, smp.pixels, &A);
  }
  return A;
}

bool FinishAdaptationGain(ControllerModel* m, std::string* why) {
  AdaptationGain& g = m->gamma;
  auto fail = [why](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  const Matrix12d I = Matrix12d::Identity();
  switch (g.choice) {
    case GammaChoice::kScalar:
      g.G = g.P1 = I;
      return true;
    case GammaChoice::kMatrix: {
      const Eigen::LLT<Matrix12d> llt(g.G);
      if (llt.info() != Eigen::Success || !g.G.allFinite()) return fail("gamma_matrix: not positive definite");
      g.P1 = llt.solve(I);
      g.P1 = 0.5 * (g.P1 + g.P1.transpose()).eval();
      return true;
    }
    case GammaChoice::kInformation: {
      if (m->history != HistoryMode::kOffline || m->offline_samples.empty())
        return fail("gamma = information: needs history = offline with samples");
      if (!(g.epsilon > 0) || !std::isfinite(g.epsilon)) return fail("gamma_epsilon: > 0");
      const Matrix12d A = OfflineInformation(*m);
      const double s = A.trace() / kThetaSize;
      if (!(s > 0) || !std::isfinite(s)) return fail("gamma = information: the offline samples carry no information");
      g.P1 = (A + g.epsilon * s * I) / s;
      const Eigen::LLT<Matrix12d> llt(g.P1);
      if (llt.info() != Eigen::Success) return fail("gamma = information: A + eps s I not positive definite");
      g.G = llt.solve(I);
      g.G = 0.5 * (g.G + g.G.transpose()).eval();
      return true;
    }
  }
  return fail("gamma: unknown choice");
}

ControllerModel MakeControllerModel(const Scenario& s) {
  ControllerModel m;
  m.robot = s.controller_robot ? *s.controller_robot : s.robot;
  m.features = s.features;
  m.gains = s.gains;
  m.xi_d = ProjectFeatures(s.robot, s.features, s.camera.Theta(), s.task.desired_q).xi;
  m.theta_hat0 = s.estimate.Theta();
  m.history = s.adaptation.history;
  m.record_period = s.adaptation.record_period;
  m.record_max = s.adaptation.record_max;
  if (s.adaptation.history == HistoryMode::kOffline) m.offline_samples = s.adaptation.samples;
  m.joint_period = s.sim.mode == SimMode::kSampled ? s.sim.joint_period : 0.0;
  m.gamma.choice = s.adaptation.gamma;
  m.gamma.G = s.adaptation.gamma_matrix;
  m.gamma.epsilon = s.adaptation.gamma_epsilon;
  m.gamma.beta = s.adaptation.least_squares;
  std::string why;
  if (!FinishAdaptationGain(&m, &why)) throw std::invalid_argument("MakeControllerModel: " + why);
  return m;
}

const char* ToString(ControllerStatus s) {
  switch (s) {
    case ControllerStatus::kOk: return "ok";
    case ControllerStatus::kNonFiniteInput: return "non_finite_input";
    case ControllerStatus::kNoVisiblePoint: return "no_visible_point";
  }
  return "unknown";
}

namespace {
const ControllerModel& Checked(const ControllerModel& m) {
  std::string why;
  if (!m.IsValid(&why)) throw std::invalid_argument("ControllerModel: " + why);
  return m;
}
int Capacity(const ControllerModel& m) {
  const int offline = m.history == HistoryMode::kOffline ? static_cast<int>(m.offline_samples.size()) : 0;
  return std::max({1, m.history == HistoryMode::kRecorded ? m.record_max : 1, offline});
}
}  // namespace

AdaptiveController::AdaptiveController(const ControllerModel& model)
    : model_(Checked(model)), n_(model.robot.n()), p_(model.features.p()),
      history_(Capacity(model), model.features.p()) {
  xi_.resize(2 * p_);
  q_.resize(n_);
  dq_held_.resize(n_);
  q_prev_.resize(n_);
  held_.W.resize(n_, kThetaSize);
  Reset();
}

void AdaptiveController::Reset() {
  history_ = SampleHistory(Capacity(model_), p_);
  if (model_.history == HistoryMode::kOffline) {
    for (const ImageSample& smp : model_.offline_samples) {
      PositionFeatures(model_.robot, model_.features, smp.q, &ws_.robot, &ws_.features);
      history_.Add(smp.t, smp.q, ws_.features, smp.pixels, &change_);
    }
  }
  change_ = HistoryChange{};
  held_.valid = false;
  held_.W.setZero();
  YtY_current_.setZero();
  dq_held_.setZero();
  have_q_prev_ = false;
  k_record_ = 0;
  theta_hat_ = model_.theta_hat0;
  P_ = model_.gains.K1 * model_.gamma.P1;
  UpdateHeldYtY();
}

bool AdaptiveController::Finite(const Eigen::Ref<const Eigen::VectorXd>& v) const {
  return v.allFinite();
}

void AdaptiveController::UpdateHeldYtY() {
  held_.YtY = YtY_current_ + history_.YtY();
  eig_valid_ = false;
}

void AdaptiveController::HoldImage(const Visibility& visible) {
  const FeatureData<double>& fd = ws_.features;
  held_.W.setZero();
  YtY_current_.setZero();
  for (int i = 0; i < p_; ++i) {
    if (!visible.test(i)) continue;
    const Vector2d x = xi_.segment<2>(2 * i), xd = model_.xi_d.segment<2>(2 * i);
    held_.W.noalias() += fd.J[i].transpose() * WBlock<double>(model_.gains.Kp, x - xd, 0.5 * (x + xd));
    const Mat2x12<double> Y = ProjectionRegressor<double>(fd.x[i], x);
    YtY_current_.noalias() += Y.transpose() * Y;
  }
  held_.valid = true;
}

void AdaptiveController::Offer(double t) {
  change_ = HistoryChange{};
  if (model_.history != HistoryMode::kRecorded) return;
  const double eps = 1e-9 * std::max(1.0, t);
  if (t + eps < k_record_ * model_.record_period) return;
  history_.Offer(t, q_, ws_.features, xi_, &change_);
  while (k_record_ * model_.record_period <= t + eps) ++k_record_;
}

ControllerStatus AdaptiveController::OnImage(double t, const Eigen::Ref<const Eigen::VectorXd>& q,
                                             const Eigen::Ref<const Eigen::VectorXd>& xi,
                                             const Visibility& visible) {
  if (q.size() != n_ || xi.size() != 2 * p_ || !std::isfinite(t) || !Finite(q))
    return ControllerStatus::kNonFiniteInput;
  bool any = false, all = true;
  for (int i = 0; i < p_; ++i) {
    if (!visible.test(i)) {
      all = false;
      continue;
    }
    if (!std::isfinite(xi(2 * i)) || !std::isfinite(xi(2 * i + 1))) return ControllerStatus::kNonFiniteInput;
    any = true;
  }
  if (!any) return ControllerStatus::kNoVisiblePoint;
  q_ = q;
  xi_ = xi;
  PositionFeatures(model_.robot, model_.features, q_, &ws_.robot, &ws_.features);
  HoldImage(visible);
  if (all) Offer(t); else change_ = HistoryChange{};
  UpdateHeldYtY();
  return ControllerStatus::kOk;
}

ControllerStatus AdaptiveController::Record(double t, const Eigen::Ref<const Eigen::VectorXd>& q,
                                            const Eigen::Ref<const Eigen::VectorXd>& xi) {
  if (q.size() != n_ || xi.size() != 2 * p_ || !std::isfinite(t) || !Finite(q) || !Finite(xi))
    return ControllerStatus::kNonFiniteInput;
  q_ = q;
  xi_ = xi;
  PositionFeatures(model_.robot, model_.features, q_, &ws_.robot, &ws_.features);
  Offer(t);
  UpdateHeldYtY();
  return ControllerStatus::kOk;
}

ControllerStatus AdaptiveController::Torque(double, const Eigen::Ref<const Eigen::VectorXd>& q,
                                            const Eigen::Ref<const Eigen::VectorXd>& dq, VectorNd* tau) {
  if (q.size() != n_ || dq.size() != n_ || !Finite(q) || !Finite(dq)) return ControllerStatus::kNonFiniteInput;
  q_ = q;
  dq_held_ = dq;
  ComputeKinematics(model_.robot, q_, &ws_.robot);
  ComputeDynamics(model_.robot, &ws_.robot);
  LawTerms<double> terms;
  EvaluateHeldLaw(model_, held_, ws_.robot.G, dq_held_, theta_hat_, &terms);
  *tau = terms.tau;
  return ControllerStatus::kOk;
}

ControllerStatus AdaptiveController::TorqueFromEncoders(double t, const Eigen::Ref<const Eigen::VectorXd>& q,
                                                        VectorNd* tau) {
  if (q.size() != n_ || !Finite(q)) return ControllerStatus::kNonFiniteInput;
  VectorNd dq = VectorNd::Zero(n_);
  if (have_q_prev_ && model_.joint_period > 0) dq = (q - q_prev_) / model_.joint_period;
  q_prev_ = q;
  have_q_prev_ = true;
  return Torque(t, q, dq, tau);
}

Vector12d AdaptiveController::ThetaHatRate() const {
  const Vector12d r = uvs::ThetaHatRate<double>(model_.gains.K1, model_.gains.K2, held_.W, dq_held_,
                                                Vector12d(held_.YtY * theta_hat_));
  return PreconditionedRate<double>(model_.gamma, model_.gains.K1,
                                    model_.gamma.LeastSquares() ? &P_ : nullptr, r);
}

ControllerStatus AdaptiveController::Advance(double dt) {
  if (!std::isfinite(dt) || dt < 0) return ControllerStatus::kNonFiniteInput;
  HeldFlow flow;
  if (Flow(&flow)) {
    theta_hat_ = flow.ThetaAt(dt);
  } else {
    AdvanceLeastSquares(dt);
  }
  return ControllerStatus::kOk;
}

// The eigenbasis of the held law, once per held M (OnImage and history changes invalidate it).
void AdaptiveController::UpdateBasis() {
  if (eig_valid_) return;
  const AdaptationGain& g = model_.gamma;
  if (g.IsScalar()) {
    Eigen::SelfAdjointEigenSolver<Matrix12d> es(held_.YtY);
    V_ = es.eigenvectors();
    lambda_ = es.eigenvalues();
  } else {
    P_basis_ = g.LeastSquares() ? P_ : Matrix12d(model_.gains.K1 * g.P1);
    Eigen::GeneralizedSelfAdjointEigenSolver<Matrix12d> es(held_.YtY, P_basis_);
    V_ = es.eigenvectors();
    lambda_ = es.eigenvalues();
    VtP_ = V_.transpose() * P_basis_;
    tau_basis_ = 0.0;
  }
  eig_valid_ = true;
}

bool AdaptiveController::Flow(HeldFlow* flow) {
  if (model_.gamma.LeastSquares()) return false;
  UpdateBasis();
  flow->V = V_;
  flow->w = lambda_;
  if (model_.gamma.IsScalar()) {
    flow->rho = model_.gains.K2 * lambda_;
    flow->c0 = V_.transpose() * theta_hat_;
    flow->b = V_.transpose() * Vector12d((1.0 / model_.gains.K1) * (held_.W.transpose() * dq_held_));
  } else {
    flow->rho = (model_.gains.K1 * model_.gains.K2) * lambda_;
    flow->c0 = VtP_ * theta_hat_;
    flow->b = V_.transpose() * Vector12d(held_.W.transpose() * dq_held_);
  }
  return true;
}

// P theta-hat' = w - kappa M theta-hat, P = P_b + beta tau M (tau: time since the basis).
// With M v = mu P_b v, V^T P_b V = I: theta-hat = V c and (1 + beta mu tau) c_k' = b_k -
// kappa mu c_k, b = V^T w, so c_k - b_k / (kappa mu) scales by ((1 + beta mu tau1) /
// (1 + beta mu tau0))^(-kappa / beta) (by e^{-kappa mu dt} when beta = 0).
void AdaptiveController::AdvanceLeastSquares(double dt) {
  UpdateBasis();
  const double kappa = model_.gains.K1 * model_.gains.K2, beta = model_.gamma.beta;
  Vector12d c = VtP_ * theta_hat_;
  const Vector12d b = V_.transpose() * (held_.W.transpose() * dq_held_);
  for (int k = 0; k < kThetaSize; ++k) {
    const double mu = lambda_(k), r = kappa * mu;
    // integral of dtau / (1 + beta mu tau) over the tick; the exponent is -kappa mu times it
    const double bm = beta * mu;
    const double integral = bm != 0.0 ? std::log1p(bm * dt / (1.0 + bm * tau_basis_)) / bm : dt;
    const double e = -kappa * mu * integral;
    const double phi = r != 0.0 ? -std::expm1(e) / r : integral;
    c(k) = std::exp(e) * c(k) + phi * b(k);
  }
  theta_hat_ = V_ * c;
  tau_basis_ += dt;
  P_ = P_basis_ + (beta * tau_basis_) * held_.YtY;
}

}  // namespace uvs
