#include "core/held_flow.hpp"

#include <cmath>

namespace uvs {

namespace {

// (1 - e^{-y}) / y, 1 at y = 0; expm1 keeps it exact to round-off for every y.
double P1(double y) { return y != 0.0 ? -std::expm1(-y) / y : 1.0; }

// Below this |x| the closed forms of B and C lose more than about two digits to cancellation
// (C's numerator is x^2 / 3 out of terms of order 1), and the series converge fast: their
// terms fall as (2|x|)^j / (j + 3)!, below 1e-18 of the first by j = 18 at |x| = 1/2.
constexpr double kSeriesBelow = 0.5;
constexpr int kSeriesTerms = 24;
constexpr double kTermNegligible = 1e-17;  // below half an ulp of the sum

}  // namespace

// B = sum_j (-1)^j (2^{j+1} - 1) x^j / (j+2)!,  C = sum_j (-1)^j (2^{j+2} - 2) x^j / (j+3)!:
// from p1(y) = sum_k (-y)^k / (k+1)!, the constant and (for C) linear terms cancelling exactly.
void HeldFlowWeights(double x, double* A, double* B, double* C) {
  *A = P1(2.0 * x);
  if (std::abs(x) > kSeriesBelow) {
    const double p = P1(x), p2 = *A;
    *B = (p - p2) / x;
    *C = (1.0 - 2.0 * p + p2) / (x * x);
    return;
  }
  double b = 0.0, c = 0.0;
  double xj = 1.0, two = 2.0;           // x^j (signed: (-x)^j), 2^{j+1}
  double fact2 = 2.0, fact3 = 6.0;      // (j+2)!, (j+3)!
  for (int j = 0; j < kSeriesTerms; ++j) {
    const double tb = (two - 1.0) * xj / fact2, tc = (2.0 * two - 2.0) * xj / fact3;
    b += tb;
    c += tc;
    // The terms fall monotonically from j = 1 on (|2x| <= 1): stop once neither moves its sum.
    if (j > 0 && std::abs(tb) <= kTermNegligible * std::abs(b) && std::abs(tc) <= kTermNegligible * std::abs(c)) break;
    xj *= -x;
    two *= 2.0;
    fact2 *= j + 3;
    fact3 *= j + 4;
  }
  *B = b;
  *C = c;
}

Vector12d HeldFlow::ThetaAt(double s) const {
  Vector12d c;
  for (int k = 0; k < kThetaSize; ++k) {
    const double r = rho(k);
    const double phi = r != 0.0 ? -std::expm1(-r * s) / r : s;
    c(k) = std::exp(-r * s) * c0(k) + phi * b(k);
  }
  return V * c;
}

double HeldFlow::ResidualIntegral(double s) const {
  double sum = 0.0;
  for (int k = 0; k < kThetaSize; ++k) {
    if (w(k) == 0.0) continue;
    double A, B, C;
    HeldFlowWeights(rho(k) * s, &A, &B, &C);
    sum += w(k) * s * (c0(k) * c0(k) * A + s * (2.0 * c0(k) * b(k) * B + s * b(k) * b(k) * C));
  }
  return sum;
}

}  // namespace uvs
