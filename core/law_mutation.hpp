// Deliberately wrong laws, for the tests that show the Lyapunov check catching each (spec §7
// lists them). Not installed: no program outside uvs's own tests has a use for them.
#pragma once

#include "core/law_eval.hpp"

namespace uvs {

enum class LawVariant : int {
  kCorrect = 0,
  kNoHalfTerm,            ///< (a) the 1/2 z-dot term dropped from W
  kHalfTermFlipped,       ///< (b) its sign flipped
  kTorqueFromTrueTheta,   ///< (c) tau built from W theta (the true theta); theta-hat still adapts
  kAdaptationK1Doubled,   ///< (d) the adaptive law uses 2 K1
};

/// A law policy for EvaluateLaw (see SpecLaw) chosen at run time; kCorrect is SpecLaw.
struct LawUnderTest {
  LawVariant variant = LawVariant::kCorrect;
  Vector12d theta_true = Vector12d::Zero();  ///< only for kTorqueFromTrueTheta

  double BarWeight() const {
    return variant == LawVariant::kNoHalfTerm ? 1.0 : variant == LawVariant::kHalfTermFlipped ? 1.5 : 0.5;
  }
  double K1Adaptation(double K1) const {
    return variant == LawVariant::kAdaptationK1Doubled ? 2.0 * K1 : K1;
  }
  template <class S> Vec12<S> TorqueTheta(const Vec12<S>& theta_hat) const {
    return variant == LawVariant::kTorqueFromTrueTheta ? Vec12<S>(theta_true.template cast<S>()) : theta_hat;
  }
};

}  // namespace uvs
