// The upper bound c*_up (issue 13): a real boundary configuration found by Ipopt, a witness
// that `uvs model --q` can check. Minimizes E(q) subject to g_a(q) = 0 for one surface a and
// g_j(q) >= 0 for every other j (verify/boundary_problem.hpp), from starts chosen so that
// every constraint surface is searched, near q0 first:
//   1. the given seeds (e.g. the branch and bound's lowest boxes), each on its surface;
//   2. first crossings of the boundary along seeded rays from q0 (bisection), the lowest per
//      surface, on the surface crossed;
//   3. per surface, q0 + r d at `starts_per_surface` scales r geometric from 0.03 to 1 rad (one:
//      0.1 rad; every surface at one scale before the next), d towards the surface (-grad g_a
//      at q0) turned by a seeded random amount.
// Numerical: a local search; only the branch and bound's bound is proven.
#pragma once

#include <string>
#include <vector>

#include "verify/branch_and_bound.hpp"

namespace uvs {

struct BoundarySearchOptions {
  int starts_per_surface = 4;  ///< scales per surface
  int rays = 64;               ///< rays from q0 for the crossing starts
  unsigned seed = 1;
  double time_budget_s = 2.0;  ///< no new start after this
  double feasibility_tol = 1e-7;  ///< px (m for depths): a witness violates no constraint by more
};

struct BoundarySearchSummary {
  BoundaryPoint best;            ///< the lowest witness (constraint = the active surface)
  double residual = 0.0;         ///< |g_a(best.q)| in px (m for a depth surface)
  int starts = 0, converged = 0;
  bool found() const { return best.constraint >= 0; }
};

/// Runs the starts above (seeds first); q0 must satisfy every constraint for the rays.
/// `summary` keeps the best witness found so far when called again (seeds polish it).
void SearchBoundary(const BoundarySearchOptions& options, const BoundaryProblem& bp, const VectorNd& q0,
                    const VectorNd& lo, const VectorNd& hi, const std::vector<BoundaryPoint>& seeds,
                    bool with_default_starts, BoundarySearchSummary* summary);

/// g_j in px (u, v sides: g divided by z) or m (depth side); -inf where z <= 0.
double ConstraintPx(const BoundaryProblem& bp, const Numerators<double>& c, int j);

}  // namespace uvs
