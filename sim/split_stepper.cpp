// The split stepper of sim/stepper.hpp: the plant by ERKStep, theta-hat by the held law's exact
// flow (core/held_flow.hpp). Between two instants of the torque-held sampled mode the plant sees
// a constant torque and theta-hat sees constant W, Y^T Y and q-dot: the two do not interact
// until the next instant, where the Simulator restarts this stepper with the new held terms.
#include <vector>

#include "sim/cvode_util.hpp"
#include "sim/stepper.hpp"

namespace uvs {
namespace detail {
namespace {

constexpr int kTheta = kThetaSize;

class SplitStepper final : public Stepper {
 public:
  SplitStepper(OdeProblem* plant, HeldFlowSource* flows, const StepperSettings& s, double weight,
               double t0, const double* x0, double Q0)
      : flows_(flows), n2_(s.nx - kTheta), weight_(weight), x_(s.nx) {
    StepperSettings inner = s;
    inner.nx = n2_;
    inner.erk = ErkMethod::kZonneveld;
    inner_ = MakeErkStepper(plant, inner, t0, x0, Q0);
    Begin(t0, x0, Q0);
  }

  int Step(double t_stop, double* t) override {
    const int flag = inner_->Step(t_stop, t);
    if (flag < 0) return flag;
    Fill(*t, inner_->y(), x_.data(), nullptr);
    t_ = *t;
    Q_valid_ = false;  // formed when asked for (restarts, rows): the flow's integral costs
    return flag;
  }
  void SetStopTime(double t_stop) override { inner_->SetStopTime(t_stop); }
  void Restart(double t, const double* x, double Q) override {
    inner_->Restart(t, x, Q);
    Begin(t, x, Q);
  }
  double* y() override { return x_.data(); }
  double Q() override {
    if (!Q_valid_) {
      Q_ = inner_->Q() + weight_ * flow_.ResidualIntegral(t_ - t0_);
      Q_valid_ = true;
    }
    return Q_;
  }
  void Dense(double t, double* x, double* Q) override {
    double Qp = 0.0;
    inner_->Dense(t, x, Q ? &Qp : nullptr);  // the first 2n numbers
    Fill(t, x, x, Q ? &Qp : nullptr);
    if (Q) *Q = Qp;
  }
  void SetQ(double Q) override {
    Q_ = Q;
    Q_valid_ = true;
  }
  void RootsFound(int* found) override { inner_->RootsFound(found); }
  void AddStats(SolverStats* stats) override { inner_->AddStats(stats); }
  std::string FlagName(int flag) const override { return inner_->FlagName(flag); }
  const char* Name() const override { return "split"; }

 private:
  // The interval from t on: theta-hat(t) from x, the flow of the terms now held.
  void Begin(double t, const double* x, double Q) {
    if (x != x_.data())
      for (std::size_t i = 0; i < x_.size(); ++i) x_[i] = x[i];
    if (!flows_->FlowFrom(x + n2_, &flow_))
      throw cvode::SolverError("the split integrator needs a constant Gamma (not least squares)");
    t0_ = t_ = t;
    Q_ = Q;
    Q_valid_ = true;
  }
  // The whole state at t from the plant's 2n numbers (plant), into x; *Q: plant part in, total out.
  void Fill(double t, const double* plant, double* x, double* Q) const {
    if (plant != x)
      for (int i = 0; i < n2_; ++i) x[i] = plant[i];
    const double s = t - t0_;
    const Vector12d theta_hat = flow_.ThetaAt(s);
    for (int k = 0; k < kTheta; ++k) x[n2_ + k] = theta_hat(k);
    if (Q) *Q += weight_ * flow_.ResidualIntegral(s);
  }

  HeldFlowSource* flows_;
  int n2_;
  double weight_;
  std::unique_ptr<Stepper> inner_;
  std::vector<double> x_;
  HeldFlow flow_;
  double t0_ = 0.0, t_ = 0.0, Q_ = 0.0;  // the interval's start, the time reached, Q there
  bool Q_valid_ = true;
};

}  // namespace

std::unique_ptr<Stepper> MakeSplitStepper(OdeProblem* plant, HeldFlowSource* flows, const StepperSettings& s,
                                          double residual_weight, double t0, const double* x0, double Q0) {
  return std::make_unique<SplitStepper>(plant, flows, s, residual_weight, t0, x0, Q0);
}

}  // namespace detail
}  // namespace uvs
