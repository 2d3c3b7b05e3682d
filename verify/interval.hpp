// Interval arithmetic for the certificate's branch and bound (issue 13): Boost.Interval on
// double with outward rounding, sin/cos from libm widened outward, and what Eigen and
// ceres::Jet need to run the scalar-templated core (core/robot.hpp) on intervals.
//
// Rounding. +, -, *, / are Boost.Interval's rounded_arith_opp: every lower bound is computed
// as -((-a) op b) in upward rounding, so both bounds round outward, and the hardware mode
// is switched once per batch, not per operation: hold an UpwardRounding for the batch; an
// Interval operation outside one is not rigorous. The translation units that use these
// types are compiled with -frounding-math (the compiler must not fold or move floating
// point operations across the mode switch).
//
// sin/cos are not Boost's (its rounded transcendental policies call libm in a directed
// rounding mode, where glibc gives no accuracy guarantee). Here the endpoint values come
// from libm in round-to-nearest, where glibc documents at most 1 ulp of error for double
// sin/cos on x86_64, and are widened outward by kTrigUlps = 2 ulps; an extremum (+-1) is
// included whenever a critical point k pi (cos) or (k + 1/2) pi (sin) can lie in the
// interval (a test with slack, so it errs by including). This rests on libm's documented
// accuracy, not on a proof; everything else is IEEE-754 directed rounding.
#pragma once

#include <cfenv>
#include <cmath>
#include <limits>

#include <boost/numeric/interval.hpp>
#include <Eigen/Core>

namespace uvs {
namespace ival {

/// Intervals may be empty (NaN bounds) or unbounded; no operation throws.
struct Checking : boost::numeric::interval_lib::checking_base<double> {};
/// Assumes the mode is upward: set it with UpwardRounding around a batch.
using Rounding =
    boost::numeric::interval_lib::save_state_nothing<boost::numeric::interval_lib::rounded_arith_opp<double>>;

}  // namespace ival

using IntervalBase =
    boost::numeric::interval<double, boost::numeric::interval_lib::policies<ival::Rounding, ival::Checking>>;

/// A closed interval [lower, upper] of reals, outward rounded: Boost's, with constructors
/// from double only (Boost's accept any type, which makes Eigen take a matrix for a scalar).
/// It lives in uvs, so argument-dependent lookup finds the sin/cos below (exact matches,
/// preferred over Boost's templates) from the core and from ceres::Jet.
class Interval : public IntervalBase {
 public:
  Interval() : IntervalBase(0.0) {}
  Interval(double v) : IntervalBase(v) {}  // NOLINT: implicit, like a double
  Interval(double lo, double hi) : IntervalBase(lo, hi) {}
  Interval(const IntervalBase& b) : IntervalBase(b) {}  // NOLINT: results of Boost's operators
};

/// Upward rounding for the lifetime of the object, the previous mode restored after.
class UpwardRounding {
 public:
  UpwardRounding() : saved_(std::fegetround()) { std::fesetround(FE_UPWARD); }
  ~UpwardRounding() { std::fesetround(saved_); }
  UpwardRounding(const UpwardRounding&) = delete;
  UpwardRounding& operator=(const UpwardRounding&) = delete;

 private:
  int saved_;
};

namespace ival {

constexpr int kTrigUlps = 2;

inline double Down(double x, int ulps) {
  for (int k = 0; k < ulps; ++k) x = std::nextafter(x, -std::numeric_limits<double>::infinity());
  return x;
}
inline double Up(double x, int ulps) {
  for (int k = 0; k < ulps; ++k) x = std::nextafter(x, std::numeric_limits<double>::infinity());
  return x;
}

/// cos(x + shift * pi/2) over [a, b] with shift 0 (cos) or -1 (sin = cos(x - pi/2)): the
/// hull of the endpoint values and of every extremum whose abscissa may lie inside.
inline Interval CosShifted(const Interval& x, bool sine) {
  const double a = x.lower(), b = x.upper();
  // Empty, unbounded or wider than 6 (< 2 pi by a margin): the whole range.
  if (!(a <= b) || !(b - a < 6.0) || !(std::abs(a) < 1e6) || !(std::abs(b) < 1e6)) return Interval(-1.0, 1.0);
  const int mode = std::fegetround();
  std::fesetround(FE_TONEAREST);
  const double fa = sine ? std::sin(a) : std::cos(a), fb = sine ? std::sin(b) : std::cos(b);
  // Critical points c_k = (k + offset) pi, maxima for even k: k in [a/pi - offset, b/pi - offset]; the
  // computed quotients are within 1e-15 of the true ones for |x| < 1e6, the slack 1e-9 covers that.
  const double offset = sine ? 0.5 : 0.0;
  const double k_lo = std::ceil(a / M_PI - offset - 1e-9), k_hi = std::floor(b / M_PI - offset + 1e-9);
  std::fesetround(mode);
  double lo = Down(std::min(fa, fb), kTrigUlps), hi = Up(std::max(fa, fb), kTrigUlps);
  for (double k = k_lo; k <= k_hi; k += 1.0) {
    if (std::fmod(std::abs(k), 2.0) == 0.0) hi = 1.0;
    else lo = -1.0;
  }
  return Interval(std::max(lo, -1.0), std::min(hi, 1.0));
}

}  // namespace ival

inline Interval cos(const Interval& x) { return ival::CosShifted(x, false); }
inline Interval sin(const Interval& x) { return ival::CosShifted(x, true); }

inline double Lo(const Interval& x) { return x.lower(); }
inline double Hi(const Interval& x) { return x.upper(); }
inline bool IsEmpty(const Interval& x) { return !(x.lower() <= x.upper()); }
/// a intersected with b; false only when both are known and disjoint. An empty (NaN)
/// operand means "nothing known": the other one is returned.
inline bool Intersect(const Interval& a, const Interval& b, Interval* out) {
  if (IsEmpty(a)) return *out = b, true;
  if (IsEmpty(b)) return *out = a, true;
  const double lo = std::max(a.lower(), b.lower()), hi = std::min(a.upper(), b.upper());
  if (!(lo <= hi)) return false;
  *out = Interval(lo, hi);
  return true;
}
/// x^2, tight (>= 0) when x straddles 0.
inline Interval Square(const Interval& x) { return boost::numeric::square(static_cast<const IntervalBase&>(x)); }

}  // namespace uvs

namespace Eigen {
template <> struct NumTraits<uvs::Interval> : GenericNumTraits<uvs::Interval> {
  using Real = uvs::Interval;
  using NonInteger = uvs::Interval;
  using Nested = uvs::Interval;
  using Literal = uvs::Interval;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 2, AddCost = 8, MulCost = 16 };
  static Real epsilon() { return Real(std::numeric_limits<double>::epsilon()); }
  static Real dummy_precision() { return Real(1e-12); }
  static Real highest() { return Real(std::numeric_limits<double>::max()); }
  static Real lowest() { return Real(-std::numeric_limits<double>::max()); }
  static int digits10() { return 15; }
};
}  // namespace Eigen
