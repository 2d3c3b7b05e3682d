// The stages of Simulator::Run: the CVODE solver, integration from instant to instant, the
// summary. See sim/simulator.hpp.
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

std::unique_ptr<Stepper> Simulator::MakeStepper(Integrator which, double t, const double* x, double Q) {
  StepperSettings s;
  s.nx = nx_;
  s.n_roots = n_roots_;
  s.rtol = sc_.sim.rtol;
  s.atol = sc_.sim.atol;
  s.exact_jacobian = opt_.jacobian == JacobianMode::kAutoDiff;
  // least squares (spec §13): the Newton systems by the Schur complement over P's block
  if (model_.gamma.LeastSquares() && s.exact_jacobian) s.schur_block = 2 * n_ + kThetaSize;
  if (which == Integrator::kSplit)
    return MakeSplitStepper(&held_plant_, this, s, -model_.gains.K1 * model_.gains.K2, t, x, Q);
  return which == Integrator::kRk ? MakeErkStepper(this, s, t, x, Q) : MakeBdfStepper(this, s, t, x, Q);
}

// auto, sampled mode with the torque held and a constant Gamma: split (theta-hat is out of the
// steps, SplitApplies). Other sampled runs: explicit steps while the interval is within a few
// times their stability limit, BDF beyond. Costs measured on this machine (bench_sampled): an explicit step about
// 7 us (7 right-hand sides), a BDF interval from a cold restart about 270 us (17 steps, one
// AD Jacobian): BDF pays when the interval needs more than about 40 explicit steps, i.e. when
// its length times theta-hat's fastest rate exceeds about 40 x 3.3. The rate is bounded by
// the trace (HeldThetaDecayRateBound), at most 11 times the largest eigenvalue (rank 11).
constexpr double kExplicitStiffnessLimit = 150.0;

Integrator Simulator::ChooseIntegrator(double interval) const {
  if (opt_.integrator != Integrator::kAuto) return opt_.integrator;
  if (!sampled_) return Integrator::kBdf;
  if (SplitApplies(sc_)) return Integrator::kSplit;
  return interval * HeldThetaDecayRateBound(loop_) > kExplicitStiffnessLimit ? Integrator::kBdf : Integrator::kRk;
}

// The interval from t on is stepped by `which`: restarted at t from the state in force (the
// other integrator's when it changes), or created there.
void Simulator::UseIntegrator(Integrator which, double t, bool restart) {
  std::unique_ptr<Stepper>& slot = which == Integrator::kRk ? rk_ : which == Integrator::kBdf ? bdf_ : split_;
  ++intervals_;
  if (which == Integrator::kBdf) ++bdf_intervals_;
  if (!slot) {
    slot = MakeStepper(which, t, State(), st_ ? st_->Q() : 0.0);
  } else if (restart || slot.get() != st_) {
    slot->Restart(t, st_->y(), st_->Q());
  }
  st_ = slot.get();
}

// Initial checks the integrator's roots cannot see (they only catch a leaving feature).
void Simulator::CheckInitialImage() {
  if (!has_image_) return;
  const Image im = ProjectFeatures(sc_.robot, sc_.features, plant_.theta, sc_.task.q0);
  for (int i = 0; i < p_; ++i) {
    const double u = im.xi(2 * i), v = im.xi(2 * i + 1);
    const std::array<double, 4> m = BorderMargins(sc_.camera, u, v);
    if (*std::min_element(m.begin(), m.end()) < 0) {
      sum_->status = SimulationStatus::kStopped;
      sum_->reason = "point " + std::to_string(i + 1) + " is outside the image at t = 0 (u = " +
                     Fmt(u) + ", v = " + Fmt(v) + " px)";
      return;
    }
  }
}

double Simulator::NextInstant() const {
  double tn = sc_.sim.duration;
  if (sampled_) tn = std::min(tn, k_cam_ * Ts_);
  if (loop_.torque_held) tn = std::min(tn, k_joint_ * Tj_);
  if (!sampled_ && sc_.adaptation.history == HistoryMode::kRecorded) tn = std::min(tn, ctrl_.next_record_time());
  return tn;
}

// The error crosses the band between two step ends: bisect on the dense output.
double Simulator::LocateCrossing(double ta, double tb, bool entering) {
  double* w = work_.data();
  while (tb - ta > opt_.convergence_time_tol) {
    const double tm = 0.5 * (ta + tb);
    st_->Dense(tm, w, nullptr);
    const bool in = ErrorPx(w) <= sc_.sim.converged_px;
    if (in == entering) tb = tm; else ta = tm;
  }
  return tb;
}

// After the integrator returned `flag` at t_: a failure, a budget, a non-finite state end the run.
bool Simulator::CheckStep(int flag) {
  SimulationSummary& sum = *sum_;
  if (flag < 0) {
    sum.status = rhs_nonfinite_ ? SimulationStatus::kStopped : SimulationStatus::kFailed;
    const std::string flag_name = st_->FlagName(flag);
    sum.reason = std::string(rhs_nonfinite_ ? "stopped: " : "failed: ") + st_->Name() + " flag " +
                 std::to_string(flag) + " (" + flag_name + ") at t = " + Fmt(t_) + " s" +
                 (rhs_message_.empty() ? "" : ": " + rhs_message_) +
                 (solver_message_.empty() ? "" : " [" + solver_message_ + "]");
    return false;
  }
  // The budgets (sim/budget.hpp): a hopeless stiff run ends in a second with the reason.
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  if (opt_.progress && wall >= next_progress_) {
    opt_.progress(t_, wall);
    next_progress_ = wall + opt_.progress_interval_s;
  }
  if (BudgetExceeded(opt_, sc_, ++steps_taken_, sum.solver.restarts, t_, wall, &sum.reason)) {
    sum.status = SimulationStatus::kBudgetExceeded;
    return false;
  }
  if (steps_taken_ > opt_.max_steps) {
    sum.status = SimulationStatus::kFailed;
    sum.reason = "failed: more than " + std::to_string(opt_.max_steps) + " steps by t = " + Fmt(t_) + " s";
  }
  const double* y = st_->y();
  for (int i = 0; i < nx_; ++i) {
    if (!std::isfinite(y[i])) {
      sum.status = SimulationStatus::kStopped;
      sum.reason = "stopped: non-finite state at t = " + Fmt(t_) + " s";
      return false;
    }
  }
  return true;
}

void Simulator::RootStop() {
  std::vector<int> found(n_roots_, 0);
  st_->RootsFound(found.data());
  for (int r = 0; r < n_roots_; ++r) {
    if (!found[r]) continue;
    sum_->status = SimulationStatus::kStopped;
    if (r < p_) {
      sum_->reason = "stopped: point " + std::to_string(r + 1) + " reached the minimum depth " +
                     Fmt(opt_.min_depth) + " m at t = " + Fmt(t_, 9) + " s";
    } else {
      const int i = (r - p_) / 4, side = (r - p_) % 4;
      const char* where[] = {"u < 0", "u > width", "v < 0", "v > height"};
      sum_->reason = "stopped: point " + std::to_string(i + 1) + " left the image (" + where[side] +
                     ") at t = " + Fmt(t_, 9) + " s";
    }
    return;
  }
}

// One accepted step (t_prev, t_]: output rows inside it, the run's extremes, band crossings,
// a stop on convergence, roots.
void Simulator::AfterStep(int flag, double t_prev) {
  const SimSpec& spec = sc_.sim;
  while (k_out_ <= n_out_ && k_out_ * spec.output_period < t_ - 1e-12 * std::max(1.0, t_)) {
    const double to = k_out_ * spec.output_period;
    double Q = 0.0;
    st_->Dense(to, work_.data(), &Q);
    Capture(to, work_.data(), Q);
    ++k_out_;
  }
  const Eigen::VectorXd f_start = last_;
  const double e = Track(st_->y());
  tracked_at_ = t_;
  if (NearPeak(f_start) || NearPeak(last_)) RefinePeaks(t_prev, t_, f_start);
  if ((e <= spec.converged_px) != inside_) {
    const double tc = LocateCrossing(t_prev, t_, !inside_);
    inside_ = !inside_;
    if (inside_) entered_at_ = tc;
    if (inside_ && spec.stop_on_convergence) {
      double Q = 0.0;
      st_->Dense(tc, st_->y(), &Q);
      st_->SetQ(Q);
      t_ = tc;
      sum_->status = SimulationStatus::kConverged;
      sum_->reason = "converged: inside " + Fmt(spec.converged_px) + " px at t = " + Fmt(tc, 9) +
                     " s (stop_on_convergence)";
      return;
    }
  }
  if (flag == kRootFound) RootStop();
}

// A segment ends at an instant: the clocks act, and a row at every camera instant and at
// output times that fall on it.
void Simulator::AtInstant(double t_stop) {
  t_ = t_stop;
  ProcessInstants(t_, st_->y());
  // The torque that starts at the instant; the image there was tracked at the step's end.
  if (tracked_at_ == t_) TrackJoints(st_->y());
  else Track(st_->y());
  const bool camera_instant = sampled_ && std::abs(t_ - (k_cam_ - 1) * Ts_) <= 1e-9 * std::max(1.0, t_);
  bool output_here = false;
  while (k_out_ <= n_out_ && k_out_ * sc_.sim.output_period <= t_ + 1e-12 * std::max(1.0, t_)) {
    output_here = true;
    ++k_out_;
  }
  if (camera_instant || output_here || t_ >= sc_.sim.duration)
    Capture(t_, st_->y(), st_->Q());
}

// Integrates from instant to instant, restarting the integrator at each (the held terms jump
// there).
void Simulator::Integrate() {
  bool first_segment = true;
  while (sum_->status == SimulationStatus::kNotRun && t_ < sc_.sim.duration) {
    const double t_stop = NextInstant();
    UseIntegrator(ChooseIntegrator(t_stop - t_), t_, !first_segment);
    if (!first_segment) ++sum_->solver.restarts;
    first_segment = false;
    st_->SetStopTime(t_stop);
    bool segment_done = t_stop <= t_;
    while (!segment_done && sum_->status == SimulationStatus::kNotRun) {
      const double t_prev = t_;
      const int flag = st_->Step(t_stop, &t_);
      if (!CheckStep(flag)) break;
      AfterStep(flag, t_prev);
      if (flag == kStopTimeReached || t_ >= t_stop) segment_done = true;
    }
    if (sum_->status != SimulationStatus::kNotRun) break;
    AtInstant(t_stop);
  }
}

void Simulator::Summarize(SimulationResult* result) {
  SimulationSummary& sum = *sum_;
  const double band = sc_.sim.converged_px;
  sum.t_final = t_;
  sum.final_error_px = ErrorPx(State());
  sum.max_error_px = max_error_;
  sum.max_abs_tau = max_abs_tau_;
  sum.max_abs_dq = max_abs_dq_;
  sum.max_torque = max_abs_tau_.size() ? max_abs_tau_.maxCoeff() : 0.0;
  sum.min_depth = min_depth_;
  if (has_image_) sum.min_image_margin_px = min_margin_;
  const Eigen::Map<const Eigen::VectorXd> xf(State(), nx_);
  sum.theta_angle_deg = ThetaAngle(xf.segment<kThetaSize>(2 * n_), plant_.theta) * 180.0 / M_PI;
  {
    const VectorNd qf = xf.head(n_);
    const Eigen::VectorXd px = sampled_ && have_measurement_
                                   ? measured_
                                   : ProjectFeatures(sc_.robot, sc_.features, plant_.theta, qf).xi;
    const double rp = Reprojection(t_, xf.segment<kThetaSize>(2 * n_), qf, px);
    if (std::isfinite(rp)) sum.final_reprojection_px = rp;
  }
  if (inside_) sum.convergence_time_s = entered_at_;
  if (sum.status == SimulationStatus::kNotRun) {
    if (sum.final_error_px <= band) {
      sum.status = SimulationStatus::kConverged;
      sum.reason = "converged: inside " + Fmt(band) + " px from t = " + Fmt(entered_at_, 9) + " s";
    } else {
      sum.status = SimulationStatus::kNotConverged;
      sum.reason = "not converged: " + Fmt(sum.final_error_px, 4) + " px at t = " + Fmt(t_) +
                   " s (band " + Fmt(band) + " px)";
    }
  }
  Derive(result);
}

void Simulator::Run(SimulationResult* result) {
  sum_ = &result->summary;
  jac_ = MakeJacobian(n_, model_.gamma.LeastSquares());
  Eigen::VectorXd x0(nx_);
  x0.head(2 * n_ + kThetaSize) << sc_.task.q0, sc_.task.dq0, sc_.estimate.Theta();
  if (model_.gamma.LeastSquares()) PackP(Matrix12d(model_.gains.K1 * model_.gamma.P1), x0.data() + 2 * n_ + kThetaSize);
  result->theta_true = plant_.theta;
  result->theta_hat0 = sc_.estimate.Theta();
  // The controller took the offline samples in its constructor, each kept in order (its
  // capacity holds them all): the log numbers them 0, 1, ... as the history does.
  for (std::size_t k = 0; k < model_.offline_samples.size(); ++k) {
    const ImageSample& smp = model_.offline_samples[k];
    LawWorkspace<double> lw;
    PositionFeatures(model_.robot, model_.features, smp.q, &lw.robot, &lw.features);
    history_log_.Record(HistoryChange{true, static_cast<long>(k), -1}, smp.t, smp.q, lw.features, smp.pixels);
  }
  work_.resize(nx_);
  start_ = x0;
  wall0_ = std::chrono::steady_clock::now();
  t_ = 0.0;
  ProcessInstants(0.0, x0.data());
  Track(x0.data());
  CheckInitialImage();
  Capture(0.0, x0.data(), 0.0);
  inside_ = ErrorPx(x0.data()) <= sc_.sim.converged_px;
  entered_at_ = inside_ ? 0.0 : NAN;
  n_out_ = static_cast<long>(std::floor(sc_.sim.duration / sc_.sim.output_period + 1e-9));
  k_out_ = 1;
  try {
    Integrate();
  } catch (const SolverError& e) {
    // What was computed up to here is kept and written.
    sum_->status = SimulationStatus::kFailed;
    sum_->reason = std::string("failed: ") + e.what() + " at t = " + Fmt(t_) + " s" +
                   (solver_message_.empty() ? "" : " [" + solver_message_ + "]");
  }
  // The last state: a final row wherever the run ended.
  Capture(t_, State(), st_ ? st_->Q() : 0.0);
  try {
    for (std::unique_ptr<Stepper>* s : {&rk_, &bdf_, &split_})
      if (*s) (*s)->AddStats(&sum_->solver);
  } catch (const SolverError&) {
    // counts only: the run's results stand
  }
  sum_->solver.integrator = split_ ? "split" : !rk_ ? "bdf" : !bdf_ ? "rk" : "rk, bdf on " + std::to_string(bdf_intervals_) +
                                                                   " of " + std::to_string(intervals_) + " intervals";
  sum_->wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  Summarize(result);
}

// Derived columns (shared/spec/files.md), computed after the timed loop.

}  // namespace detail
}  // namespace uvs
