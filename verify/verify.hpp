// uvs verify: numeric checks of the proofs along a simulated trajectory (spec §7-§9), a
// convergence diagnosis (Theorem 2) and a certified region (Ipopt). Each pass/fail check
// exists because it can fail: tests run deliberately wrong laws and degenerate estimates.
//   VerifyOptions options;  VerifyReport report;
//   Verify(options, scenario, simulation, &report);  // report.passed
#pragma once

#include <optional>
#include <utility>
#include <string>
#include <vector>

#include "core/scenario.hpp"
#include "sim/simulate.hpp"
#include "verify/lyapunov.hpp"

namespace uvs {

struct VerifyOptions {
  bool strict = false;             ///< sampled / noisy / delayed runs: identity and rise are checks
  double identity_factor = 100.0;  ///< identity residual tolerance, x rtol (spec §7)
  double rise_factor = 10.0;       ///< V rise tolerance, x rtol x V(0) (spec §7)
  std::vector<double> lambda_grid; ///< empty: 31 values, 10^-3 .. 10^3
  double psi_tol = 1e-6;           ///< sigma_2 / sigma_1 of psi above this (spec §9)
  double L_tol = 1e-9;             ///< sigma_n / sigma_1 of L-hat above this: rank n
  double skew_tol = 1e-6;          ///< |sym(Hdot - 2C)| / |Hdot - 2C|, Hdot by differences
  double rank_noise_factor = 10.0; ///< Proposition 2 on the normalized stack (spec §8)
  double rank_rel_tol = 1e-10;
  double coplanar_tol = 1e-6;
  // Diagnosis (information, not pass/fail)
  double tail_fraction = 0.2;      ///< the end window: this fraction of the run
  double stall_velocity = 1e-4;    ///< rad/s: |qdot| below this over the window is "at rest"
  double stall_decrease = 1e-3;    ///< at rest and the error fell by less than this (relative): stalled
  double stall_L_rel = 1e-2;       ///< |L-hat dxi| / (|L-hat| |dxi|) below this: in the invariant set
  // Certified region (information): continuous mode with image_size only
  bool certificate = true;
  double margin_px = 0.0;          ///< image border margin
  double min_depth = 0.05;         ///< m
  int starts = 4;                  ///< Ipopt starts per constraint surface, at scales 0.03 .. 1 rad from q0 (was: in all)
  unsigned seed = 1;
  double certificate_budget_s = 10.0;  ///< wall time of the whole certificate (Ipopt + branch and bound)
  double certificate_gap = 1e-3;       ///< the branch and bound stops at this relative gap
  bool IsValid(std::string* why) const;
};

enum class Verdict { kPass, kFail, kNotApplicable };
const char* ToString(Verdict v);  ///< "pass", "fail", "not applicable"

struct Check {
  std::string name;
  Verdict verdict = Verdict::kNotApplicable;
  double value = 0.0;
  double tolerance = 0.0;
  double t_worst = 0.0;
  std::string note;  ///< why not applicable, or what the value means
};

/// Diagnosis::remaining_time_s: the two halves of the end window decay at rates within this
/// factor of each other, or the tail is not taken for an exponential.
// (2 let thesis-sim2 at 20 s, rates 0.27 and 0.18 /s, forecast 1.7 s for a band 42 s away.)
constexpr double kExponentialRatio = 1.25;

struct Diagnosis {
  std::string state = "not run";  ///< "converged" | "converging" | "stalled"
  std::string note;
  double final_error_px = 0.0, band_px = 0.0;
  double tail_decay_rate = 0.0;   ///< 1/s, fitted to log(error) over the end window
  double tail_decay_rate_first = 0.0, tail_decay_rate_second = 0.0;  ///< 1/s, the same over its two halves
  /// converging with an exponential tail (the halves' rates within a factor
  /// kExponentialRatio of each other): time to the band at the window's rate, and at the halves' rates
  /// (the range); none when the decay is not exponential (a slowing creep).
  std::optional<double> remaining_time_s;
  std::optional<std::pair<double, double>> remaining_time_range_s;
  double tail_max_qdot = 0.0;     ///< rad/s
  double L_dxi_relative = 0.0;    ///< |L-hat dxi| / (|L-hat| |dxi|) at the end
  double theta_angle_deg_start = 0.0, theta_angle_deg_end = 0.0;
  std::string theta_trend;        ///< "to zero" | "decreasing" | "flat" | "increasing"
};

struct Certificate {
  bool computed = false;
  std::string reason;           ///< why not computed, or the outcome in words
  double c_star = 0.0;          ///< = c_star_lower: the value certification (and K1_max, angle_max) uses
  double c_star_lower = 0.0;    ///< proven: min of the image term (lambda = 1) over the boundary >= this
  bool has_upper = false;       ///< a witness was found
  double c_star_upper = 0.0;    ///< E at a boundary configuration found numerically (boundary_q): c* <= this
  double gap_relative = 0.0;    ///< (upper - lower) / upper
  bool boundary_empty = false;  ///< proven: no configuration reaches the boundary
  std::string proven = "c_star_lower";
  std::string search_status;    ///< the branch and bound's: gap reached, search complete, time budget, box budget
  long boxes_processed = 0, boxes_open = 0;
  double boxes_per_second = 0.0, wall_time_s = 0.0;
  double lambda = 0.0;          ///< the best lambda
  double V0 = 0.0;              ///< V_lambda(x0) at that lambda
  double c_lambda = 0.0;        ///< lambda c_star
  bool certified = false;
  VectorNd boundary_q;          ///< the upper bound's witness
  std::string boundary_constraint;  ///< which constraint is active there
  int boundary_index = -1;          ///< 5 (point - 1) + side; side: u = m, u = W - m, v = m, v = H - m, depth
  double boundary_residual = 0.0;   ///< |g(boundary_q)|: how exactly it lies on the boundary
  std::optional<double> K1_max;     ///< the largest K1 that certifies (others fixed)
  std::optional<double> angle_max_deg;  ///< the largest initial parameter angle that certifies
  int starts = 0, converged_starts = 0;
  std::string note =
      "c_star_lower is proven by interval branch and bound (outward-rounded arithmetic; libm sin/cos widened by 2 ulps); "
      "c_star_upper is a numerical witness (Ipopt), checkable with uvs model --q";
};

struct VerifyReport {
  std::vector<Check> checks;
  Diagnosis diagnosis;
  Certificate certificate;
  Table timeseries;  ///< every check's measured value over time
  bool passed = false;
  std::string BriefReport() const;
};

/// Evaluates every check over `sim` (a simulation of `s`: its trajectory and history).
void Verify(const VerifyOptions& options, const Scenario& s, const SimulationResult& sim,
            VerifyReport* report);

/// The certified region alone (spec §7, issue 5): c*(lambda), the best lambda, V_lambda(x0).
Certificate CertifyRegion(const VerifyOptions& options, const Scenario& s);

/// The image term E(q) = 1/2 sum_i z_i dxi_i^T Kp dxi_i under the true camera (lambda = 1).
double ImageTerm(const Scenario& s, const VectorNd& q);

}  // namespace uvs
