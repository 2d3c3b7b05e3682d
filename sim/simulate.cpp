// The simulator's callbacks, clocks and tracking (spec §6-§8, §11). See sim/simulator.hpp.
#include "sim/simulator.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace uvs {
namespace detail {

int Simulator::Guard(const double* v, int m, const char* what) {
  for (int i = 0; i < m; ++i) {
    if (!std::isfinite(v[i])) {
      rhs_message_ = what;
      rhs_nonfinite_ = true;
      return 1;
    }
  }
  return 0;
}

int Simulator::F(double, const double* x, double* f) {
  try {
    if (Guard(x, nx_, "non-finite state")) return 1;
    ClosedLoopRhs(plant_, loop_, x, f, &ws_);
    return Guard(f, nx_, "non-finite right-hand side");
  } catch (const std::exception& e) {
    rhs_message_ = e.what();
    return -1;
  }
}

// H q-ddot = tau_held - C q-dot - G: the plant inside a joint interval (spec §11).
int Simulator::HeldPlant::F(double, const double* x, double* f) {
  Simulator& s = *s_;
  const int n = s.n_;
  try {
    if (s.Guard(x, 2 * n, "non-finite state")) return 1;
    PlantRate(*s.plant_.robot, x, s.loop_.tau_held, &s.ws_.plant.robot, f);
    return s.Guard(f, 2 * n, "non-finite right-hand side");
  } catch (const std::exception& e) {
    s.rhs_message_ = e.what();
    return -1;
  }
}

// V-dot expected's plant part (spec §7); the split stepper adds -K1 K2 |Y theta-hat|^2's
// integral from the flow.
int Simulator::HeldPlant::QuadRate(const double* x, double* qdot) {
  const Simulator& s = *s_;
  const VectorNd dq = Eigen::Map<const Eigen::VectorXd>(x + s.n_, s.n_);
  const Gains& g = s.model_.gains;
  qdot[0] = LyapunovRateExpected(g.Kv, dq, g.K1, g.K2, 0.0);  // |Y theta-hat|^2 counted apart
  return 0;
}

bool Simulator::FlowFrom(const double* theta_hat0, HeldFlow* flow) {
  ctrl_.SetThetaHat(Eigen::Map<const Vector12d>(theta_hat0));
  return ctrl_.Flow(flow);
}

int Simulator::Jacobian(const double* x, SUNMatrix J) {
  try {
    jac_->Evaluate(plant_, loop_, x, J);
    return 0;
  } catch (const std::exception& e) {
    rhs_message_ = e.what();
    return -1;
  }
}

int Simulator::RootFunctions(const double* x, double* g) {
  const Image im = ProjectFeatures(sc_.robot, sc_.features, plant_.theta,
                                   Eigen::Map<const Eigen::VectorXd>(x, n_));
  for (int i = 0; i < p_; ++i) {
    g[i] = im.z(i) - opt_.min_depth;
    if (has_image_) {
      const std::array<double, 4> m = BorderMargins(sc_.camera, im.xi(2 * i), im.xi(2 * i + 1));
      for (int side = 0; side < 4; ++side) g[p_ + 4 * i + side] = m[side];
    }
  }
  return 0;
}

int Simulator::QuadRate(const double* x, double* qdot) {
  try {
    const VectorNd dq = Eigen::Map<const Eigen::VectorXd>(x + n_, n_);
    const Gains& g = model_.gains;
    // Vdot expected (spec §7) with the true q-dot and the Y in force.
    qdot[0] = LyapunovRateExpected(g.Kv, dq, g.K1, g.K2, LoopProjectionResidualSq(plant_, loop_, x, &ws_),
                                   model_.gamma.beta);
    return 0;
  } catch (const std::exception& e) {
    rhs_message_ = e.what();
    return -1;
  }
}

void Simulator::SolverMessage(const std::string& message) { solver_message_ = message; }

double Simulator::ErrorPx(const double* x) {
  const Image im = ProjectFeatures(sc_.robot, sc_.features, plant_.theta,
                                   Eigen::Map<const Eigen::VectorXd>(x, n_));
  return MaxPointError(im.xi - model_.xi_d);
}

void Simulator::TrackJoints(const double* x) {
  // A held torque is the one in force (ClosedLoopOutputs would return it after evaluating the
  // kinematics, the dynamics and the law for nothing: at every step end).
  const VectorNd tau = loop_.torque_held ? loop_.tau_held.cwiseAbs() : ClosedLoopOutputs(plant_, loop_, x, &ws_).tau.cwiseAbs();
  const Eigen::Map<const Eigen::VectorXd> dq(x + n_, n_);
  if (last_.size() != 2 * n_ + 1) last_ = Eigen::VectorXd::Zero(2 * n_ + 1);
  last_.head(n_) = tau;
  last_.segment(n_, n_) = dq.cwiseAbs();
  if (max_abs_tau_.size() == 0) {
    max_abs_tau_ = tau;
    max_abs_dq_ = dq.cwiseAbs();
    return;
  }
  max_abs_tau_ = max_abs_tau_.cwiseMax(tau);
  max_abs_dq_ = max_abs_dq_.cwiseMax(dq.cwiseAbs());
}

double Simulator::Track(const double* x) {
  TrackJoints(x);
  const Image im = ProjectFeatures(sc_.robot, sc_.features, plant_.theta,
                                   Eigen::Map<const Eigen::VectorXd>(x, n_));
  const double e = MaxPointError(im.xi - model_.xi_d);
  for (int i = 0; i < p_; ++i) {
    min_depth_ = std::min(min_depth_, im.z(i));
    if (has_image_) {
      for (double m : BorderMargins(sc_.camera, im.xi(2 * i), im.xi(2 * i + 1))) min_margin_ = std::min(min_margin_, m);
    }
  }
  max_error_ = std::max(max_error_, e);
  last_(2 * n_) = e;
  return e;
}

// Limits are checked against the run's peaks (|tau_j| by tune, |qdot_j|, the image error), and
// a smooth peak usually falls between step ends: sampled at step ends only, the torque's read up
// to 2.5e-6 low on thesis-sim2 (more than the 1e-6 tune allows), and the fewer the steps (one
// per 2 ms interval in sampled mode) the more is missed. So a step whose start or end is within
// kPeakBand of a running maximum gets a sample at its midpoint from the dense output, and where
// the parabola through start, midpoint and end peaks inside the step, one more at its vertex.
// The band catches a second, slightly higher peak between two lower step ends; steps far from
// every maximum (most, once the motion settles away from its peaks) cost nothing. A held torque
// is constant inside a step: its extremes are at the instants, where it is tracked.
constexpr double kPeakBand = 1e-4;

double Simulator::RunMax(int k) const {
  return k < n_ ? max_abs_tau_(k) : k < 2 * n_ ? max_abs_dq_(k - n_) : max_error_;
}

bool Simulator::NearPeak(const Eigen::VectorXd& f) const {
  if (f.size() != 2 * n_ + 1 || max_abs_tau_.size() != n_) return true;
  for (int k = loop_.torque_held ? n_ : 0; k <= 2 * n_; ++k)
    if (f(k) >= (1 - kPeakBand) * RunMax(k)) return true;
  return false;
}

void Simulator::RefinePeaks(double t_prev, double t, const Eigen::VectorXd& f_start) {
  const double h = t - t_prev;
  if (!(h > 0) || f_start.size() != 2 * n_ + 1) return;
  const Eigen::VectorXd f_end = last_;
  double* w = work_.data();
  st_->Dense(t_prev + 0.5 * h, w, nullptr);
  Track(w);
  const Eigen::VectorXd f_mid = last_;
  for (int k = loop_.torque_held ? n_ : 0; k <= 2 * n_; ++k) {
    const double curvature = f_start(k) - 2 * f_mid(k) + f_end(k);
    if (!(curvature < 0)) continue;
    const double offset = 0.5 * (f_start(k) - f_end(k)) / curvature;  // in half steps from the midpoint
    if (!(std::abs(offset) < 1)) continue;
    const double vertex = f_mid(k) - 0.125 * (f_start(k) - f_end(k)) * (f_start(k) - f_end(k)) / curvature;
    if (vertex < (1 - kPeakBand) * RunMax(k)) continue;  // not a candidate for the peak
    st_->Dense(t_prev + 0.5 * h * (1 + offset), w, nullptr);
    Track(w);
  }
  last_ = f_end;  // the next step starts here
}

void Simulator::LogHistoryChange(double t, const VectorNd& q, const Eigen::VectorXd& xi) {
  if (!ctrl_.last_change().changed) return;
  LawWorkspace<double> lw;
  PositionFeatures(model_.robot, model_.features, q, &lw.robot, &lw.features);
  history_log_.Record(ctrl_.last_change(), t, q, lw.features, xi);
}

// The camera: the true image, then noise (u1, v1, u2, ...), then rounding, then the delay
// line; the released frame goes to the controller (spec §11).
void Simulator::CameraInstant(double t, const VectorNd& q) {
  Measurement m;
  m.q = q;
  m.xi = ProjectFeatures(sc_.robot, sc_.features, plant_.theta, q).xi;
  if (sc_.noise.pixel_sigma > 0.0)
    for (int i = 0; i < m.xi.size(); ++i) m.xi(i) += sc_.noise.pixel_sigma * noise_.Normal();
  if (sc_.noise.quantize)
    for (int i = 0; i < m.xi.size(); ++i) m.xi(i) = std::round(m.xi(i));
  delay_line_.push_back(m);
  if (static_cast<int>(delay_line_.size()) <= sc_.sim.delay_samples) return;
  const Measurement released = delay_line_.front();
  delay_line_.pop_front();
  if (ctrl_.OnImage(t, released.q, released.xi) != ControllerStatus::kOk)
    throw SolverError("the controller refused a camera frame at t = " + Fmt(t) + " s");
  measured_ = released.xi;
  have_measurement_ = true;
  LogHistoryChange(t, released.q, released.xi);
}

// The joint loop's torque from its own q, q-dot and theta-hat, with the held W.
void Simulator::JointInstant(const VectorNd& q, const VectorNd& dq, const Vector12d& theta_hat) {
  const double t = k_joint_ * Tj_;
  ++k_joint_;
  ctrl_.SetThetaHat(theta_hat);
  const ControllerStatus st = sc_.sim.velocity == VelocitySource::kDifference
                                  ? ctrl_.TorqueFromEncoders(t, q, &loop_.tau_held)
                                  : ctrl_.Torque(t, q, dq, &loop_.tau_held);
  if (st != ControllerStatus::kOk) throw SolverError("the controller refused the joint state at t = " + Fmt(t) + " s");
  loop_.dq_held = ctrl_.held_dq();
}

// The instants of both clocks and of recording at time t (spec §8, §11). Camera before
// joint loop, so a joint instant that coincides with a camera instant uses the new W.
void Simulator::ProcessInstants(double t, const double* x) {
  const double eps = 1e-9 * std::max(1.0, t);
  const Eigen::Map<const Eigen::VectorXd> X(x, nx_);
  const VectorNd q = X.head(n_), dq = X.segment(n_, n_);
  if (sampled_ && std::abs(t - k_cam_ * Ts_) <= eps) {
    ++k_cam_;
    CameraInstant(t, q);
  }
  if (!sampled_ && sc_.adaptation.history == HistoryMode::kRecorded &&
      std::abs(t - ctrl_.next_record_time()) <= eps) {
    const Eigen::VectorXd xi = ProjectFeatures(sc_.robot, sc_.features, plant_.theta, q).xi;
    ctrl_.Record(t, q, xi);
    LogHistoryChange(t, q, xi);
  }
  if (loop_.torque_held && std::abs(t - k_joint_ * Tj_) <= eps) JointInstant(q, dq, X.segment<kThetaSize>(2 * n_));
}

void Simulator::Capture(double t, const double* x, double Q) {
  if (!opt_.record_trajectory) return;
  const LawTerms<double> terms = ClosedLoopOutputs(plant_, loop_, x, &ws_);
  if (!rows_.empty() && std::abs(rows_.back().t - t) <= 1e-12 * std::max(1.0, t)) rows_.pop_back();
  RawRow r;
  r.t = t;
  r.x = Eigen::Map<const Eigen::VectorXd>(x, nx_);
  r.tau = terms.tau;
  r.Ytheta_sq = terms.Ytheta_sq;
  r.Q = Q;
  if (sampled_ && have_measurement_) r.measured = measured_;
  rows_.push_back(std::move(r));
}


}  // namespace detail
}  // namespace uvs
