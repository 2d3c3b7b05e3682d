// The simulator's internals (not installed): the Simulator object Simulate drives, split over
// sim/simulate.cpp (callbacks, clocks, tracking), sim/integrate.cpp (the stages of Run),
// sim/outputs.cpp (rows and the public entry points) and sim/jacobian.cpp (the AD Jacobian).
#pragma once

#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/controller.hpp"
#include "core/format.hpp"
#include "sim/closed_loop.hpp"
#include "sim/cvode_util.hpp"
#include "sim/noise.hpp"
#include "sim/simulate.hpp"
#include "sim/stepper.hpp"

namespace uvs {
namespace detail {

using namespace cvode;

// ---------------------------------------------------------------------------------------------
// The exact Jacobian: forward-mode AD of ClosedLoopRhs with N = 2n + 12 derivative slots.

class JacobianEvaluator {
 public:
  virtual ~JacobianEvaluator() = default;
  virtual void Evaluate(const Plant& plant, const LoopController& ctrl, const double* x,
                        SUNMatrix J) = 0;
};

/// The exact Jacobian for n joints (forward-mode AD of ClosedLoopRhs, N = 2n + 12 slots; with
/// least squares, spec §13, P's 78 columns are analytic: see sim/jacobian.cpp).
std::unique_ptr<JacobianEvaluator> MakeJacobian(int n, bool least_squares = false);

inline std::string Fmt(double v, int prec = 6) { return FormatSig(v, prec); }

// One trajectory row as captured during integration; derived columns are computed after
// the timed loop.
struct RawRow {
  double t;
  Eigen::VectorXd x;
  VectorNd tau;
  double Ytheta_sq;
  double Q;                  // integral of Vdot_expected
  Eigen::VectorXd measured;  // sampled: the measurement in force (empty before the first)
};

struct Measurement {
  VectorNd q;
  Eigen::VectorXd xi;  // 2p, noisy and quantized as the camera gives it
};

// The controller of the run: the scenario's, with the test-only law variant.
inline ControllerModel RunControllerModel(const Scenario& s) { return MakeControllerModel(s); }

// ---------------------------------------------------------------------------------------------

class Simulator final : private OdeProblem, private HeldFlowSource {
 public:
  Simulator(const SimulationOptions& options, const Scenario& s)
      : opt_(options), sc_(s), n_(s.robot.n()), p_(s.features.p()), nx_(2 * n_ + kThetaSize + (s.adaptation.least_squares > 0 ? kPTriangle : 0)),
        noise_(s.noise.seed), model_(RunControllerModel(s)), ctrl_(model_), held_plant_(this) {
    plant_.robot = &sc_.robot;
    plant_.features = &sc_.features;
    plant_.theta = sc_.camera.Theta();
    sampled_ = sc_.sim.mode == SimMode::kSampled;
    Ts_ = sc_.sim.sample_period;
    Tj_ = sampled_ ? sc_.sim.joint_period : 0.0;
    loop_.model = &model_;
    loop_.shares_plant_model = !sc_.controller_robot.has_value();
    loop_.YtY_history = &ctrl_.history().YtY();
    loop_.held_image = sampled_ ? &ctrl_.held() : nullptr;
    loop_.torque_held = sampled_ && Tj_ > 0.0;
    loop_.tau_held = VectorNd::Zero(n_);
    loop_.dq_held = VectorNd::Zero(n_);
    loop_.law.variant = opt_.law;
    if (opt_.law == LawVariant::kTorqueFromTrueTheta) loop_.law.theta_true = plant_.theta;
    has_image_ = sc_.camera.has_image_size;
    n_roots_ = p_ * (has_image_ ? 5 : 1);
  }

  void Run(SimulationResult* result);

 private:
  // The integrators' callbacks (sim/stepper.hpp): never throw; recoverable (1) or fatal (-1)
  // with the message kept.
  int F(double t, const double* x, double* f) override;
  int QuadRate(const double* x, double* qdot) override;
  int RootFunctions(const double* x, double* g) override;
  int Jacobian(const double* x, SUNMatrix J) override;
  void SolverMessage(const std::string& message) override;
  bool FlowFrom(const double* theta_hat0, HeldFlow* flow) override;
  int Guard(const double* v, int m, const char* what);  // 1 with the message if v has a non-finite

  // The split integrator's problem: the plant alone under the held torque, x = (q, q-dot),
  // and V-dot's plant part -q-dot^T Kv q-dot as its quadrature.
  class HeldPlant final : public OdeProblem {
   public:
    explicit HeldPlant(Simulator* s) : s_(s) {}
    int F(double t, const double* x, double* f) override;
    int QuadRate(const double* x, double* qdot) override;
    int RootFunctions(const double* x, double* g) override { return s_->RootFunctions(x, g); }
    int Jacobian(const double*, SUNMatrix) override { return -1; }  // explicit steps only
    void SolverMessage(const std::string& message) override { s_->SolverMessage(message); }

   private:
    Simulator* s_;
  };

  double ErrorPx(const double* x);  // max_i |xi_i - xi_d,i| under the true camera
  // The run's extremes with state x; last_ = (|tau|, |qdot|, error px) there (2n + 1).
  double Track(const double* x);      // returns ErrorPx
  void TrackJoints(const double* x);  // |tau| and |qdot| only
  // Peaks inside the last step (t_prev, t) from the dense output, for steps whose start
  // (f_start) or end (last_) is near a running maximum (see the definition).
  double RunMax(int k) const;
  bool NearPeak(const Eigen::VectorXd& f) const;
  void RefinePeaks(double t_prev, double t, const Eigen::VectorXd& f_start);
  void ProcessInstants(double t, const double* x);
  void CameraInstant(double t, const VectorNd& q);
  void JointInstant(const VectorNd& q, const VectorNd& dq, const Vector12d& theta_hat);
  void LogHistoryChange(double t, const VectorNd& q, const Eigen::VectorXd& xi);
  void Capture(double t, const double* x, double Q);
  void Derive(SimulationResult* result);
  double Reprojection(double t, const Vector12d& th, const VectorNd& q, const Eigen::VectorXd& pixels);
  // The stages of Run.
  std::unique_ptr<Stepper> MakeStepper(Integrator which, double t, const double* x, double Q);
  Integrator ChooseIntegrator(double interval) const;  // for the interval that starts
  void UseIntegrator(Integrator which, double t, bool restart);
  void CheckInitialImage();
  double NextInstant() const;
  double LocateCrossing(double ta, double tb, bool entering);
  bool CheckStep(int flag);  // false: the run ends at this step (status and reason set)
  void AfterStep(int flag, double t_prev);
  void RootStop();
  void AtInstant(double t_stop);
  void Integrate();
  void Summarize(SimulationResult* result);

  const SimulationOptions& opt_;
  const Scenario& sc_;
  const int n_, p_, nx_;
  Plant plant_;
  PixelNoise noise_;
  ControllerModel model_;
  AdaptiveController ctrl_;  // sampled mode: steps as a robot's controller would
  LoopController loop_;      // what the right-hand side sees of it
  HeldPlant held_plant_;     // the split integrator's problem
  LoopWorkspace<double> ws_;
  std::unique_ptr<JacobianEvaluator> jac_;
  bool sampled_ = false, has_image_ = false;
  double Ts_ = 0.0, Tj_ = 0.0;
  int n_roots_ = 0;
  std::string rhs_message_, solver_message_;
  bool rhs_nonfinite_ = false;

  // sampled-data state
  long k_cam_ = 0, k_joint_ = 0;
  std::deque<Measurement> delay_line_;
  bool have_measurement_ = false;
  Eigen::VectorXd measured_;        // the pixels the held image terms were formed from
  HistoryLog history_log_;          // every sample ever kept (history.csv)

  // The integrator and the run's bookkeeping across the stages of Run.
  std::unique_ptr<Stepper> rk_, bdf_, split_;  // created when first used
  Stepper* st_ = nullptr;              // the one stepping
  Eigen::VectorXd start_;              // x(0)
  // The state reached: the integrator's, or x(0) before any (a run stopped at t = 0).
  const double* State() { return st_ ? st_->y() : start_.data(); }
  long bdf_intervals_ = 0, intervals_ = 0;
  double tracked_at_ = NAN;            // the time of the last step end Track saw
  Eigen::VectorXd work_;  // nx: dense output
  SimulationSummary* sum_ = nullptr;
  double t_ = 0.0;
  bool inside_ = false;
  double entered_at_ = NAN;
  long k_out_ = 1, n_out_ = 0, steps_taken_ = 0;
  double next_progress_ = 0.0;  // s of wall time
  std::chrono::steady_clock::time_point wall0_;

  std::vector<RawRow> rows_;
  double max_error_ = 0.0;
  VectorNd max_abs_tau_, max_abs_dq_;
  Eigen::VectorXd last_;            // (|tau|, |qdot|, error) at the last Track
  double min_depth_ = std::numeric_limits<double>::infinity();
  double min_margin_ = std::numeric_limits<double>::infinity();
};


}  // namespace detail
}  // namespace uvs
