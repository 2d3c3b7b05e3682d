// uvs simulate: the closed loop integrated by CVODES (BDF, Newton, dense direct solver),
// continuous or sampled (spec §6-§8, §11). Ceres-style entry point:
//   SimulationOptions options;  SimulationResult result;
//   Simulate(options, scenario, &result);  // result.summary.status says how it ended
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/scenario.hpp"
#include "core/history.hpp"
#include "sim/budget.hpp"

namespace uvs {

/// Deliberately wrong laws for uvs's own tests (core/law_mutation.hpp, not installed); the
/// value-initialized LawVariant{} is the law of the spec.
enum class LawVariant : int;

enum class JacobianMode {
  kAutoDiff,          ///< exact, ceres::Jet through ClosedLoopRhs
  kFiniteDifference,  ///< CVODE's internal difference quotients
};

/// Which integrator steps between two instants of the clocks (README "Integrators").
enum class Integrator {
  kAuto,  ///< continuous mode: bdf; sampled mode with the torque held (joint_period > 0) and a
          ///< constant Gamma: split; other sampled runs: rk, and bdf on an interval where
          ///< theta-hat's held decay is too fast for explicit steps (a stiff run)
  kBdf,   ///< CVODES BDF (variable order, Newton on the exact Jacobian), restarted at every
          ///< instant: robust under any stiffness, but every restart begins at order 1
  kRk,    ///< ARKODE ERKStep, Dormand-Prince 5(4): one-step, its step size carries across
          ///< instants, no Jacobian; limited by stability on a stiff run
  kSplit, ///< torque held (spec §11: joint_period > 0), constant Gamma only: inside a joint
          ///< interval theta-hat does not act on the plant, so ERKStep integrates q, q-dot alone
          ///< and theta-hat (and V-dot's theta-hat part) follows the held law's exact flow
          ///< (core/held_flow.hpp, the controller's own Advance); no stiffness from theta-hat
};
const char* ToString(Integrator i);  ///< "auto", "bdf", "rk", "split"
/// Whether Integrator::kSplit applies to s: sampled mode with the torque held (sim.joint_period
/// > 0) and a constant Gamma (no least squares). kSplitNeeds says it for error messages.
bool SplitApplies(const Scenario& s);
extern const char* const kSplitNeeds;
/// The integrator named by ToString's names; false for any other name.
bool IntegratorFromString(const std::string& name, Integrator* out);
/// What the integrators do, one line, for help texts (the CLI's, Python's docstring).
extern const char* const kIntegratorHelp;

struct SimulationOptions {
  JacobianMode jacobian = JacobianMode::kAutoDiff;  ///< bdf only (rk needs no Jacobian)
  Integrator integrator = Integrator::kAuto;
  long max_steps = 5'000'000;     ///< CVODE steps over the whole run (beyond: status failed)
  /// Resource bounds (sim/budget.hpp; README "Resource limits"). A run whose trajectory.csv or
  /// history.csv could get more rows than this is refused before it starts.
  long max_output_rows = 1'000'000;
  /// A recorded history's work bound: candidates (one per record instant) times record_max.
  /// Each candidate that enters a full history re-rates every kept sample (a QR and an SVD of
  /// the stack without it: about 13 us per kept sample on this machine), so the default, 4e6,
  /// bounds that work to about a minute; a run over it is refused before it starts.
  double max_history_work = 4e6;
  /// Steps allowed before status budget_exceeded: > 0 a total, 0 = paced by the simulated time
  /// reached (BudgetExceeded in sim/budget.hpp), < 0 = none.
  long step_budget = 0;
  double max_wall_time = 0.0;     ///< s of integration before budget_exceeded; 0 = no limit
  double min_depth = 1e-3;        ///< m; "depth reaching 0" is detected here, before the
                                  ///< projection's singularity at z = 0
  double convergence_time_tol = 1e-6;  ///< s; crossings located on the dense output
  bool record_trajectory = true;  ///< false: integrate and summarize only (benchmarks)
  /// Called from the integration loop with the simulated time reached (s) and the wall time
  /// spent (s), at most every progress_interval_s of wall time (a long sampled run shows it is
  /// alive: `uvs simulate` prints it on stderr after 2 s). Must not throw.
  std::function<void(double t, double wall_s)> progress;
  double progress_interval_s = 1.0;
  LawVariant law{};  ///< test-only (continuous mode): deliberately wrong laws; {} = the spec's

  bool IsValid(std::string* why) const;
};

/// kBudgetExceeded: refused before the run (too many output rows) or stopped by the step or
/// wall-time budget; like kStopped and kFailed, the run did not reach its end.
enum class SimulationStatus { kNotRun, kConverged, kNotConverged, kStopped, kFailed, kBudgetExceeded };
const char* ToString(SimulationStatus s);  ///< "not_run", "converged", ..., "budget_exceeded"

struct SolverStats {
  long steps = 0, rhs_evals = 0, jac_evals = 0, error_test_fails = 0, nonlinear_conv_fails = 0;
  long restarts = 0;  ///< integrator restarts at sample/record instants
  /// The integrator(s) that stepped: "bdf", "rk", "split", or "rk, bdf on N of M intervals" (auto).
  std::string integrator;
};

struct SimulationSummary {
  SimulationStatus status = SimulationStatus::kNotRun;
  std::string reason = "not run";
  double t_final = 0.0;         ///< s, where the run ended
  double final_error_px = 0.0;  ///< max over points of |dxi_i| at the end
  double max_error_px = 0.0;     ///< extremes are taken at every integrator step end and instant
  std::optional<double> convergence_time_s;  ///< first time after which the error stays in band
  double max_torque = 0.0;      ///< max over time and joints of |tau_j| (N m), gravity included
  VectorNd max_abs_tau;         ///< per joint max over time of |tau_j| (N m)
  VectorNd max_abs_dq;          ///< per joint max over time of |qdot_j| (rad/s)
  double min_depth = 0.0;       ///< m, smallest depth of any point
  std::optional<double> min_image_margin_px;  ///< with image_size: closest approach to the border
  double theta_angle_deg = 0.0; ///< angle between theta-hat(T) and theta (spec §10)
  /// reprojection_px (spec §13) of theta-hat(T): none where some z-hat <= 0
  std::optional<double> final_reprojection_px;
  double V0 = 0.0, V_final = 0.0;  ///< V_lambda, lambda = 1
  SolverStats solver;
  double wall_time_s = 0.0;     ///< integration only
  std::string BriefReport() const;
};

/// A table of named columns; NaN means "no value" (written as an empty CSV field).
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  int Column(const std::string& name) const;  ///< -1 when absent
};

struct SimulationResult {
  SimulationSummary summary;
  Table trajectory;                   ///< columns of shared/spec/files.md, plus Vdot_integral
  std::vector<HistorySample> history; ///< every sample kept (history != "current")
  Vector12d theta_true = Vector12d::Zero();
  Vector12d theta_hat0 = Vector12d::Zero();
};

/// Runs the scenario. Never throws for a run that goes wrong: the status says so, and what
/// was computed up to then is in the result. Throws std::invalid_argument for invalid options.
void Simulate(const SimulationOptions& options, const Scenario& scenario, SimulationResult* result);

}  // namespace uvs
