// core/held_flow.hpp: theta-hat's exact flow over a held interval and its residual integral
// (the Lyapunov quadrature's theta-hat part in the split integrator). Oracles: composite
// Gauss-Legendre quadrature of the defining integrals, the controller's own rate formula
// (ThetaHatRate) for the derivative, and Advance for the values.
#include <cmath>
#include <cstdio>
#include <functional>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "core/controller.hpp"
#include "core/held_flow.hpp"
#include "io/scenario_io.hpp"

namespace uvs {
namespace {

// Composite 5-point Gauss-Legendre on [a, b] with `panels` panels: on these smooth integrands
// (exponentials with rates up to 60 over the interval, 2000 panels) exact to round-off.
double Integrate(const std::function<double(double)>& f, double a, double b, int panels = 2000) {
  static const double x[5] = {0.0, -0.5384693101056831, 0.5384693101056831, -0.9061798459386640,
                              0.9061798459386640};
  static const double w[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665,
                              0.2369268850561891, 0.2369268850561891};
  const double h = (b - a) / panels;
  double sum = 0.0;
  for (int p = 0; p < panels; ++p) {
    const double mid = a + (p + 0.5) * h;
    for (int k = 0; k < 5; ++k) sum += w[k] * f(mid + 0.5 * h * x[k]);
  }
  return 0.5 * h * sum;
}

TEST(HeldFlow, WeightsAreTheirDefiningIntegralsOnBothSidesOfTheSeriesSwitch) {
  // A(x) = int_0^1 e^{-2xu} du, B(x) = int_0^1 e^{-xu} phi(u) du, C(x) = int_0^1 phi(u)^2 du
  // with phi(u) = (1 - e^{-xu}) / x (u at x = 0): ResidualIntegral's weights at s = 1.
  for (double x : {0.0, 1e-9, -1e-7, 1e-4, 0.1, 0.3, 0.4999, 0.5, 0.5001, 0.7, 1.0, 3.0, 13.0, 30.0}) {
    auto phi = [x](double u) { return x != 0.0 ? -std::expm1(-x * u) / x : u; };
    const double A = Integrate([x](double u) { return std::exp(-2 * x * u); }, 0, 1);
    const double B = Integrate([&](double u) { return std::exp(-x * u) * phi(u); }, 0, 1);
    const double C = Integrate([&](double u) { return phi(u) * phi(u); }, 0, 1);
    double a, b, c;
    HeldFlowWeights(x, &a, &b, &c);
    // Round-off of the quadrature's 10 000 terms and of the closed forms' cancellation just
    // above the switch (C's numerator x^2/3 out of terms of order 1: two digits at x = 0.5).
    constexpr double kRel = 1e-12;
    EXPECT_NEAR(a, A, kRel * A) << "x = " << x;
    EXPECT_NEAR(b, B, kRel * B) << "x = " << x;
    EXPECT_NEAR(c, C, kRel * C) << "x = " << x;
  }
}

// A held interval of thesis-sim2 (K2 made stiff: K2 l_max s ~ 50 over 10 ms) with some q-dot.
struct HeldCase {
  Scenario s;
  ControllerModel model;
  VectorNd dq;
};

HeldCase Sim2Held(const std::vector<std::string>& set) {
  HeldCase h{LoadScenarioPreset("thesis-sim2", set), {}, Eigen::Vector3d(0.2, -0.1, 0.4)};
  h.model = MakeControllerModel(h.s);
  return h;
}

void Hold(const HeldCase& h, AdaptiveController* c) {
  const VectorNd q = h.s.task.q0;
  const Eigen::VectorXd xi = ProjectFeatures(h.s.robot, h.s.features, h.s.camera.Theta(), q).xi;
  ASSERT_EQ(c->OnImage(0.0, q, xi), ControllerStatus::kOk);
  VectorNd tau(3);
  ASSERT_EQ(c->Torque(0.0, q, h.dq, &tau), ControllerStatus::kOk);
}

void ExpectFlowExact(const HeldCase& h, const std::string& what) {
  AdaptiveController c(h.model), stepped(h.model);
  Hold(h, &c);
  Hold(h, &stepped);
  HeldFlow flow;
  ASSERT_TRUE(c.Flow(&flow)) << what;
  const Matrix12d M = c.held().YtY;
  const double T = 0.01;
  // Values: Advance from the same start, bit for bit (one arithmetic for robot and simulation).
  ASSERT_EQ(stepped.Advance(0.3 * T), ControllerStatus::kOk);
  EXPECT_EQ(flow.ThetaAt(0.3 * T), stepped.theta_hat()) << what;
  // The derivative: central differences against the law's rate at theta-hat(s). The step
  // h = 1e-7 s is far below the fastest mode's 1/rate (2e-4 s): truncation ~ (h rate)^2 = 2.5e-7
  // relative of the fast part, which has decayed by e^-12 at s = 0.7 T; round-off ~1e-16/1e-7.
  const double fd_h = 1e-7;
  for (double s : {0.0005 * T, 0.02 * T, 0.7 * T}) {
    AdaptiveController at(h.model);
    Hold(h, &at);
    at.SetThetaHat(flow.ThetaAt(s));
    const Vector12d rate = at.ThetaHatRate();
    const Vector12d fd = (flow.ThetaAt(s + fd_h) - flow.ThetaAt(s - fd_h)) / (2 * fd_h);
    constexpr double kFdRel = 1e-5;
    EXPECT_LT((fd - rate).norm(), kFdRel * rate.norm()) << what << ", s = " << s;
    // ResidualIntegral' = |Y theta-hat(s)|^2
    const Vector12d th = flow.ThetaAt(s);
    const double r = th.dot(M * th);
    const double dI = (flow.ResidualIntegral(s + fd_h) - flow.ResidualIntegral(s - fd_h)) / (2 * fd_h);
    EXPECT_NEAR(dI, r, kFdRel * r) << what << ", s = " << s;
  }
  // The integral itself against quadrature of |Y theta-hat(s)|^2 along ThetaAt. The two compute
  // theta-hat^T M theta-hat differently (sum_k w_k c_k^2 in the eigenbasis; M theta-hat directly),
  // and M's eigenvalues spread over 13 decades with theta-hat near its weak directions: they agree
  // to round-off of the eigendecomposition, eps |M| |theta-hat|^2 (not eps theta-hat^T M
  // theta-hat), once per term of the 12-term sums.
  auto residual = [&](double s) {
    const Vector12d th = flow.ThetaAt(s);
    return th.dot(M * th);
  };
  auto theta_sq = [&](double s) { return flow.ThetaAt(s).squaredNorm(); };
  const double M_norm = M.selfadjointView<Eigen::Lower>().eigenvalues().cwiseAbs().maxCoeff();
  constexpr double kRoundoffFactor = 12.0;  // one eps per term of the 12-term sums
  for (double s : {1e-6, 0.1 * T, T}) {
    const double I = Integrate(residual, 0, s);
    const double tol = kRoundoffFactor * 2.2e-16 * M_norm * Integrate(theta_sq, 0, s);
    std::printf("  %s, s = %g: |difference| / I = %.2g, allowed %.2g\n", what.c_str(), s,
                std::abs(flow.ResidualIntegral(s) - I) / I, tol / I);
    EXPECT_NEAR(flow.ResidualIntegral(s), I, tol) << what << ", s = " << s;
  }
  EXPECT_EQ(flow.ResidualIntegral(0.0), 0.0);
}

TEST(HeldFlow, ThetaAtIsAdvanceItsRateIsTheLawsAndTheIntegralIsTheResidualsScalarGamma) {
  const HeldCase h = Sim2Held({"gains.K2=2.5e-3"});
  ExpectFlowExact(h, "scalar");
}

TEST(HeldFlow, TheSameForAMatrixGamma) {
  HeldCase h = Sim2Held({"gains.K2=2.5e-3"});
  Matrix12d G = Matrix12d::Identity();
  for (int i = 0; i < 12; ++i) G(i, i) = 0.2 + 0.4 * i;
  G(0, 5) = G(5, 0) = 0.3;
  h.model.gamma.choice = GammaChoice::kMatrix;
  h.model.gamma.G = G;
  ASSERT_TRUE(FinishAdaptationGain(&h.model, nullptr));
  ExpectFlowExact(h, "matrix");
}

TEST(HeldFlow, LeastSquaresHasNoSuchFlow) {
  HeldCase h = Sim2Held({});
  h.model.gamma.beta = 1.5 * h.model.gains.K1 * h.model.gains.K2;
  ASSERT_TRUE(FinishAdaptationGain(&h.model, nullptr));
  AdaptiveController c(h.model);
  Hold(h, &c);
  HeldFlow flow;
  EXPECT_FALSE(c.Flow(&flow));
}

}  // namespace
}  // namespace uvs
