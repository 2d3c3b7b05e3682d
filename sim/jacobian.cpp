// The exact Jacobian of the closed loop: forward-mode AD (ceres::Jet) of ClosedLoopRhs, one
// instantiation per joint count, in a translation unit of its own (the heavy one to compile).
#include <stdexcept>

#include <ceres/jet.h>

#include "sim/simulator.hpp"

namespace uvs {
namespace detail {

template <int N> class JetJacobian final : public JacobianEvaluator {
 public:
  using Jet = ceres::Jet<double, N>;
  void Evaluate(const Plant& plant, const LoopController& ctrl, const double* x,
                SUNMatrix J) override {
    for (int i = 0; i < N; ++i) xj_[i] = Jet(x[i], i);
    ClosedLoopRhs(plant, ctrl, xj_, fj_, &ws_);
    for (int c = 0; c < N; ++c) {
      double* col = SUNDenseMatrix_Column(J, c);
      for (int r = 0; r < N; ++r) col[r] = fj_[r].v[c];
    }
  }

 private:
  Jet xj_[N], fj_[N];
  LoopWorkspace<Jet> ws_;
};

std::unique_ptr<JacobianEvaluator> MakeJacobian(int n) {
  switch (n) {
    case 1: return std::make_unique<JetJacobian<14>>();
    case 2: return std::make_unique<JetJacobian<16>>();
    case 3: return std::make_unique<JetJacobian<18>>();
    case 4: return std::make_unique<JetJacobian<20>>();
    case 5: return std::make_unique<JetJacobian<22>>();
    case 6: return std::make_unique<JetJacobian<24>>();
    case 7: return std::make_unique<JetJacobian<26>>();
    default: throw std::invalid_argument("unsupported joint count");
  }
}

}  // namespace detail
}  // namespace uvs
