#include "verify/lyapunov.hpp"

#include <algorithm>
#include <cmath>

namespace uvs {

LyapunovIdentity MeasureLyapunovIdentity(const Table& tab) {
  LyapunovIdentity out;
  const int ct = tab.Column("t"), cV = tab.Column("V"), cQ = tab.Column("Vdot_integral");
  if (ct < 0 || cV < 0 || cQ < 0 || tab.rows.empty()) return out;
  out.valid = true;
  out.V0 = tab.rows.front()[cV];
  out.dissipated = std::abs(tab.rows.back()[cQ]);
  double worst = 0.0, vmin = out.V0;
  for (const std::vector<double>& r : tab.rows) {
    const double dev = std::abs(r[cV] - out.V0 - r[cQ]);
    if (dev > worst) {
      worst = dev;
      out.t_worst = r[ct];
    }
    vmin = std::min(vmin, r[cV]);
    if (r[cV] - vmin > out.max_rise) {
      out.max_rise = r[cV] - vmin;
      out.t_rise = r[ct];
    }
  }
  out.residual = out.dissipated > 0.0 ? worst / out.dissipated : (worst > 0.0 ? INFINITY : 0.0);
  return out;
}

}  // namespace uvs
