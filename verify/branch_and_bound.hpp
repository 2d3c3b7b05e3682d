// A proven lower bound on the certificate's c* (issue 13) by interval branch and bound over
// the joint box (spec §7; the problem is stated in verify/boundary_problem.hpp):
//   c*_lo <= min { E(q) : g_j(q) >= 0 for all j, g_j(q) = 0 for some j, q in the box }.
// Every box is evaluated in interval arithmetic (verify/interval.hpp) through the core's
// ComputeKinematics on Intervals and on ceres::Jet<Interval, N> (interval gradients). A box
// is closed when some g_j < 0 throughout it (infeasible), when no g_j can vanish in it (no
// boundary point), or when its lower bound on E reaches the best boundary value known
// (times 1 - gap_target). The lower bound of a box is, per constraint j that can vanish in
// it, the best of: the natural enclosure of E with g_j = 0 substituted (u_i = m gives
// dxi_u = m - xi_d exactly, z_i = z_min fixes the depth), the mean-value form of E, and
// mean-value forms of Lagrangians L = E - mu_j g_j - mu_k g_k (mu_j free: g_j = 0 there;
// mu_k >= 0: g_k >= 0 there), which are flat at a constrained minimum so the boxes there
// close at width O(sqrt(gap)) instead of O(gap). The bound holds whenever the search stops:
// it is the minimum over the open boxes and the closed boxes' bounds.
//   BranchAndBoundOptions o;  BranchAndBoundSummary s;
//   BoundaryLowerBound(o, problem, lo, hi, upper_bound, &s);   // s.lower_bound
#pragma once

#include <array>
#include <limits>
#include <string>
#include <vector>

#include "verify/boundary_problem.hpp"

namespace uvs {

struct BranchAndBoundOptions {
  double time_budget_s = 8.0;  ///< wall time; the bound is valid whenever the search stops
  long max_boxes = 50000000;   ///< boxes evaluated at most
  double gap_target = 1e-3;    ///< stop when (upper - lower) / upper <= this
  double min_width = 1e-10;    ///< rad: a box narrower than this is closed with its bound, not split
  /// Which constraint sides count as boundary surfaces (u = m, u = W - m, v = m, v = H - m,
  /// depth = min). All of them for the certificate; the tests switch one off to show that the
  /// soundness oracle catches a search that misses a family. Every side still bounds feasibility.
  std::array<bool, kSides> sides{{true, true, true, true, true}};
  bool IsValid(std::string* why) const;
};

/// A boundary configuration found numerically (double precision), with its image term.
struct BoundaryPoint {
  VectorNd q;
  int constraint = -1;
  double E = std::numeric_limits<double>::infinity();
};

struct BranchAndBoundSummary {
  /// "not run" | "gap reached" | "search complete" | "time budget" | "box budget"
  std::string status = "not run";
  std::string message;
  double lower_bound = -std::numeric_limits<double>::infinity();  ///< proven: c* >= lower_bound
  double incumbent = std::numeric_limits<double>::infinity();     ///< the pruning threshold's reference (numerical)
  bool boundary_empty = false;  ///< every box closed without a boundary point (lower_bound = +inf)
  BoundaryPoint best;           ///< lowest boundary point found by projecting box centres (numerical)
  std::vector<BoundaryPoint> seeds;  ///< centres of the lowest boxes and their likeliest constraint: starts for a local search
  long boxes_processed = 0, boxes_open = 0;
  long closed_infeasible = 0, closed_no_boundary = 0, closed_by_bound = 0, closed_narrow = 0;
  double wall_time_s = 0.0;
  double BoxesPerSecond() const { return wall_time_s > 0 ? boxes_processed / wall_time_s : 0.0; }
  std::string BriefReport() const;
};

/// Lower bound on c* over the box [lo, hi] (n-vectors, rad). `upper_bound`: the best known
/// boundary value (e.g. a local search's; +inf if none), used only to close boxes: the result
/// does not depend on its correctness, only the gap does.
void BoundaryLowerBound(const BranchAndBoundOptions& options, const BoundaryProblem& bp, const VectorNd& lo,
                        const VectorNd& hi, double upper_bound, BranchAndBoundSummary* summary);

/// Interval enclosures over a box, exposed for the tests: g_j for every j (5p), and E
/// restricted to the box's feasible part (depths >= min), in the natural form with no
/// constraint substituted. Each contains every point value (E: at feasible points).
struct BoxEnclosure {
  std::vector<double> g_lo, g_hi;
  double E_lo = 0, E_hi = 0;
  bool mean_value = false;  ///< the mean-value forms were used (depths > 0 on the whole box)
};
void EncloseOnBox(const BoundaryProblem& bp, const VectorNd& lo, const VectorNd& hi, BoxEnclosure* out);

}  // namespace uvs
