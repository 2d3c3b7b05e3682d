// The Lyapunov identity of spec §7 measured along a simulated trajectory.
//
// V_lambda(t) - V_lambda(0) must equal the integral of V-dot expected = -qd^T Kv qd -
// K1 K2 |Y theta-hat|^2. The simulation integrates that integral as a CVODES quadrature
// (column Vdot_integral), so the comparison needs no finite differences of V (whose
// 0.01 s output grid would leave a 1e-2 truncation error): the residual is
//   max_t |V(t) - V(0) - Q(t)|  /  integral_0^T |V-dot expected| dt,
// the fraction of the dissipation that the identity does not account for. Since
// V-dot expected <= 0 by construction, the denominator is -Q(T).
#pragma once

#include "sim/simulate.hpp"

namespace uvs {

struct LyapunovIdentity {
  bool valid = false;      ///< false when the table lacks t, V or Vdot_integral
  double residual = 0.0;   ///< dimensionless, see above
  double t_worst = 0.0;    ///< s, where |V - V0 - Q| is largest
  double max_rise = 0.0;   ///< max_t (V(t) - min_{s <= t} V(s)), same units as V
  double t_rise = 0.0;     ///< s
  double V0 = 0.0;
  double dissipated = 0.0; ///< integral of |V-dot expected|
};

LyapunovIdentity MeasureLyapunovIdentity(const Table& trajectory);

}  // namespace uvs
