// The certificate's minimization problem (issue 13), on any scalar (double, ceres::Jet,
// Interval, Jet over Interval):
//   c* = min E(q)  over  { q : g_j(q) >= 0 for every j, g_j(q) = 0 for some j },
//   E(q) = 1/2 sum_i z_i dxi_i^T Kp dxi_i   (the image term of V_lambda at lambda = 1, spec §7)
// with 5 constraints per point i, written without division (z_i > 0 wherever they matter,
// since z_i >= z_min > 0 is one of them):
//   side 0: un_i - m z_i          (u_i >= m)           side 1: (W - m) z_i - un_i  (u_i <= W - m)
//   side 2: vn_i - m z_i          (v_i >= m)           side 3: (H - m) z_i - vn_i  (v_i <= H - m)
//   side 4: z_i - z_min
// where (un_i, vn_i, z_i) = M (x_i, 1) (spec §4) and x_i = p_E + R_E r_i (spec §3), from the
// core's ComputeKinematics. Constraint j = 5 i + side. Units: px m for sides 0-3, m for side 4.
#pragma once

#include <string>
#include <vector>

#include "core/robot.hpp"
#include "core/scenario.hpp"

namespace uvs {

constexpr int kSides = 5;

struct BoundaryProblem {
  const RobotModel* robot = nullptr;
  std::vector<Vector3d> points;  ///< feature offsets in the tool frame (m)
  Vector12d theta;               ///< the true camera, row-major M
  Eigen::VectorXd xi_d;          ///< desired pixels (2p), under theta at desired_q
  Eigen::Matrix2d Kp;
  double width = 0, height = 0;  ///< px
  double margin = 0;             ///< px
  double min_depth = 0;          ///< m
  int n = 0, p = 0;

  /// From a scenario with camera.image_size (margin px, min_depth m).
  static BoundaryProblem FromScenario(const Scenario& s, double margin, double min_depth);
  /// "point 3: v = height - margin" for constraint j.
  static std::string ConstraintName(int j);
};

/// (un_i, vn_i, z_i) for every point at q; `ws` is a reusable workspace.
template <class S> struct Numerators {
  std::array<S, kMaxPoints> un, vn, z;
};

template <class S>
void ComputeNumerators(const BoundaryProblem& bp, const VecN<S>& q, RobotData<S>* ws, Numerators<S>* out) {
  ComputeKinematics(*bp.robot, q, ws);
  const Vector12d& t = bp.theta;
  for (int i = 0; i < bp.p; ++i) {
    // x_i = p_E + R_E r_i (the formula of ComputeFeatures, without the Jacobians).
    const Vec3<S> x = ws->p_E + ws->R_E * bp.points[i].template cast<S>();
    out->un[i] = S(t(0)) * x(0) + S(t(1)) * x(1) + S(t(2)) * x(2) + S(t(3));
    out->vn[i] = S(t(4)) * x(0) + S(t(5)) * x(1) + S(t(6)) * x(2) + S(t(7));
    out->z[i] = S(t(8)) * x(0) + S(t(9)) * x(1) + S(t(10)) * x(2) + S(t(11));
  }
}

/// g_j (division-free, see the top of the file).
template <class S> S Constraint(const BoundaryProblem& bp, const Numerators<S>& c, int j) {
  const int i = j / kSides;
  switch (j % kSides) {
    case 0: return c.un[i] - S(bp.margin) * c.z[i];
    case 1: return (S(bp.width) - S(bp.margin)) * c.z[i] - c.un[i];  // W - m rounded as S rounds
    case 2: return c.vn[i] - S(bp.margin) * c.z[i];
    case 3: return (S(bp.height) - S(bp.margin)) * c.z[i] - c.vn[i];
    default: return c.z[i] - S(bp.min_depth);
  }
}

/// E = 1/2 sum_i Q(N_i) / z_i with N_i = (un_i, vn_i) - z_i xi_d,i and Q(N) = N^T Kp N
/// (= 1/2 sum z dxi^T Kp dxi for z > 0). For double and Jets; intervals have their own
/// tighter forms in branch_and_bound.cpp.
template <class S> S ImageTermOf(const BoundaryProblem& bp, const Numerators<S>& c) {
  S E(0);
  for (int i = 0; i < bp.p; ++i) {
    const S Nu = c.un[i] - S(bp.xi_d(2 * i)) * c.z[i], Nv = c.vn[i] - S(bp.xi_d(2 * i + 1)) * c.z[i];
    const S Q = S(bp.Kp(0, 0)) * Nu * Nu + (S(bp.Kp(0, 1)) + S(bp.Kp(1, 0))) * Nu * Nv + S(bp.Kp(1, 1)) * Nv * Nv;
    E += S(0.5) * Q / c.z[i];
  }
  return E;
}

}  // namespace uvs
