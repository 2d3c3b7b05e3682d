// The trajectory's derived columns (shared/spec/files.md) and the public entry points of
// sim/simulate.hpp.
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

// reprojection_px (spec §13) of theta-hat at time t: over the history samples in force (their
// points from the controller's kinematics, their stored pixels), or with history = current over
// the current points at q and their pixels (the true image in continuous mode, the measurement
// in force in sampled mode).
double Simulator::Reprojection(double t, const Vector12d& th, const VectorNd& q,
                               const Eigen::VectorXd& pixels) {
  std::vector<Vector3d> x;
  std::vector<Vector2d> xi;
  LawWorkspace<double> lw;
  auto add = [&](const VectorNd& qs, const Eigen::VectorXd& px) {
    PositionFeatures(model_.robot, model_.features, qs, &lw.robot, &lw.features);
    for (int i = 0; i < p_; ++i) {
      x.push_back(lw.features.x[i]);
      xi.push_back(px.segment<2>(2 * i));
    }
  };
  if (sc_.adaptation.history == HistoryMode::kCurrent) {
    if (pixels.size() != 2 * p_) return std::numeric_limits<double>::quiet_NaN();  // no image yet
    add(q, pixels);
  } else {
    const double eps = 1e-9 * std::max(1.0, t);
    for (const HistorySample& h : history_log_.samples())
      if (h.t <= t + eps && !(h.removed_at <= t + eps)) add(h.q, h.pixels);
  }
  return ReprojectionPx(th, x, xi);
}

void Simulator::Derive(SimulationResult* result) {
  Table& tab = result->trajectory;
  tab.columns.clear();
  tab.rows.clear();
  auto add = [&](const std::string& base, int count, int from = 1) {
    for (int i = 0; i < count; ++i) tab.columns.push_back(base + std::to_string(i + from));
  };
  tab.columns.push_back("t");
  add("q", n_);
  add("dq", n_);
  add("tau", n_);
  for (int i = 1; i <= p_; ++i) {
    tab.columns.push_back("u" + std::to_string(i));
    tab.columns.push_back("v" + std::to_string(i));
  }
  for (int i = 1; i <= p_; ++i) {
    tab.columns.push_back("eu" + std::to_string(i));
    tab.columns.push_back("ev" + std::to_string(i));
  }
  add("z", p_);
  add("theta", kThetaSize);
  for (const char* c : {"V", "Vdot_expected", "Vdot_integral", "reprojection_px", "theta_angle",
                        "au_hat", "av_hat", "u0_hat", "v0_hat", "skew_hat"})
    tab.columns.push_back(c);
  const bool ls = model_.gamma.LeastSquares();
  if (ls) add("P", kPTriangle);  // P's upper triangle, row by row (spec §13)
  if (sampled_) {
    for (int i = 1; i <= p_; ++i) {
      tab.columns.push_back("mu" + std::to_string(i));
      tab.columns.push_back("mv" + std::to_string(i));
    }
  }
  const Gains& g = model_.gains;
  bool first = true;
  for (const RawRow& r : rows_) {
    std::vector<double> row;
    row.reserve(tab.columns.size());
    row.push_back(r.t);
    const VectorNd q = r.x.head(n_), dq = r.x.segment(n_, n_);
    const Vector12d th = r.x.segment<kThetaSize>(2 * n_);
    Matrix12d P;
    if (ls) UnpackP(r.x.data() + 2 * n_ + kThetaSize, &P);
    for (int i = 0; i < 2 * n_; ++i) row.push_back(r.x(i));
    for (int i = 0; i < n_; ++i) row.push_back(r.tau(i));
    RobotData<double> rd;
    ComputeKinematics(sc_.robot, q, &rd);
    ComputeDynamics(sc_.robot, &rd);
    FeatureData<double> fd;
    ComputeFeatures(sc_.features, rd, &fd);
    const Image im = ImageOf(fd, plant_.theta);
    const Eigen::VectorXd dxi = im.xi - model_.xi_d;
    for (int i = 0; i < 2 * p_; ++i) row.push_back(im.xi(i));
    for (int i = 0; i < 2 * p_; ++i) row.push_back(dxi(i));
    for (int i = 0; i < p_; ++i) row.push_back(im.z(i));
    for (int k = 0; k < kThetaSize; ++k) row.push_back(th(k));
    const double V = model_.gamma.IsScalar()
                         ? LyapunovFunction(rd.H, dq, im.z, dxi, g.Kp, g.K1, plant_.theta, th)
                         : LyapunovFromParts(0.5 * dq.dot(rd.H * dq), ImageEnergy(im.z, dxi, g.Kp), model_.gamma,
                                             g.K1, ls ? &P : nullptr, plant_.theta, th, 1.0);
    row.push_back(V);
    row.push_back(LyapunovRateExpected(g.Kv, dq, g.K1, g.K2, r.Ytheta_sq, model_.gamma.beta));
    row.push_back(r.Q);
    row.push_back(Reprojection(r.t, th, q, sampled_ ? r.measured : im.xi));
    row.push_back(ThetaAngle(th, plant_.theta));
    std::vector<Vector3d> pts(fd.x.begin(), fd.x.begin() + p_);
    const CameraDecomposition dec = DecomposeTheta(th, pts);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (double v : {dec.K.au, dec.K.av, dec.K.u0, dec.K.v0, dec.K.skew}) row.push_back(dec.valid ? v : nan);
    if (ls)
      for (int k = 0; k < kPTriangle; ++k) row.push_back(r.x(2 * n_ + kThetaSize + k));
    if (sampled_) {
      for (int i = 0; i < 2 * p_; ++i) row.push_back(r.measured.size() ? r.measured(i) : nan);
    }
    if (first) result->summary.V0 = V;
    result->summary.V_final = V;
    first = false;
    tab.rows.push_back(std::move(row));
  }
  if (rows_.empty()) {
    // Not recorded: V at the ends still goes into the summary.
    result->summary.V0 = result->summary.V_final = std::numeric_limits<double>::quiet_NaN();
  }
  result->history = history_log_.samples();
}


}  // namespace detail

bool SimulationOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (max_steps < 1) return fail("max_steps must be >= 1");
  if (max_output_rows < 1) return fail("max_output_rows must be >= 1");
  if (!(max_history_work >= 1.0)) return fail("max_history_work must be >= 1");
  if (!(max_wall_time >= 0.0) || !std::isfinite(max_wall_time)) return fail("max_wall_time must be >= 0 and finite");
  if (!(min_depth > 0.0)) return fail("min_depth must be > 0");
  if (!(convergence_time_tol > 0.0)) return fail("convergence_time_tol must be > 0");
  if (!(progress_interval_s >= 0.0) || !std::isfinite(progress_interval_s))
    return fail("progress_interval_s must be >= 0 and finite");
  return true;
}

const char* ToString(Integrator i) {
  switch (i) {
    case Integrator::kAuto: return "auto";
    case Integrator::kBdf: return "bdf";
    case Integrator::kRk: return "rk";
    case Integrator::kSplit: return "split";
  }
  return "unknown";
}

bool SplitApplies(const Scenario& s) {
  return s.sim.mode == SimMode::kSampled && s.sim.joint_period > 0.0 && !(s.adaptation.least_squares > 0);
}

const char* const kSplitNeeds =
    "split only with sim.mode = \"sampled\", sim.joint_period > 0 (the torque held) and a constant Gamma "
    "(adaptation.least_squares = 0)";

bool IntegratorFromString(const std::string& name, Integrator* out) {
  for (Integrator i : {Integrator::kAuto, Integrator::kBdf, Integrator::kRk, Integrator::kSplit}) {
    if (name == ToString(i)) {
      *out = i;
      return true;
    }
  }
  return false;
}

const char* const kIntegratorHelp =
    "auto (continuous: bdf; sampled with the torque held: split; other sampled runs: rk, bdf on "
    "stiff intervals), bdf (CVODES, restarted at every instant), rk (ARKODE explicit Runge-Kutta, "
    "its step carried across instants) or split (torque held, constant Gamma: rk on the plant, "
    "theta-hat by the held law's exact flow); README \"Integrators\"";

const char* ToString(SimulationStatus s) {
  switch (s) {
    case SimulationStatus::kNotRun: return "not_run";
    case SimulationStatus::kConverged: return "converged";
    case SimulationStatus::kNotConverged: return "not_converged";
    case SimulationStatus::kStopped: return "stopped";
    case SimulationStatus::kFailed: return "failed";
    case SimulationStatus::kBudgetExceeded: return "budget_exceeded";
  }
  return "unknown";
}

std::string SimulationSummary::BriefReport() const {
  std::ostringstream os;
  os.precision(4);
  os << ToString(status) << ": error " << final_error_px << " px (max " << max_error_px << ")";
  if (convergence_time_s) os << ", converged at " << *convergence_time_s << " s";
  os << ", |tau| max " << max_torque << " N m, theta angle " << theta_angle_deg << " deg, "
     << solver.steps << " steps, " << solver.rhs_evals << " rhs, " << solver.jac_evals
     << " jac (" << solver.integrator << "), " << wall_time_s * 1e3 << " ms";
  return os.str();
}

int Table::Column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

void Simulate(const SimulationOptions& options, const Scenario& scenario, SimulationResult* result) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SimulationOptions: " + why);
  if (options.law != LawVariant::kCorrect && scenario.sim.mode == SimMode::kSampled)
    throw std::invalid_argument("SimulationOptions: the test-only law variants run in continuous mode only");
  if (options.integrator == Integrator::kSplit && !SplitApplies(scenario))
    throw std::invalid_argument(std::string("SimulationOptions: integrator ") + kSplitNeeds);
  *result = SimulationResult{};
  if (const std::optional<RunSizeRefusal> refused = CheckRunSize(options, scenario)) {
    result->summary.status = SimulationStatus::kBudgetExceeded;
    result->summary.reason = "budget_exceeded: refused before the run: " + refused->Message();
    return;
  }
  detail::Simulator sim(options, scenario);
  try {
    sim.Run(result);
  } catch (const cvode::SolverError& e) {
    result->summary.status = SimulationStatus::kFailed;
    result->summary.reason = std::string("failed: ") + e.what();
  }
}

}  // namespace uvs
