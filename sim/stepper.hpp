// The integrators a run steps with (internal to sim/, not installed): CVODES's BDF, ARKODE's
// explicit Runge-Kutta (ERKStep) and the split stepper (ERKStep on the plant, theta-hat by its
// exact flow), behind the few operations the Simulator needs, so that the stages of a run
// (sim/integrate.cpp) do not depend on which one is stepping.
//
// Why three (README "Integrators"): between two clock instants of the sampled mode the
// right-hand side is smooth, but it jumps at every instant (new held terms). A multistep method
// must start again there from order 1 with a small first step and a fresh Jacobian: 9 to 17
// steps and one Jacobian per 2 ms joint-loop interval. A one-step method carries its step size
// across the jump (ERKStepReset keeps the step-size history) and needs no Jacobian: about one
// step per interval. Explicit, it is limited by stability where theta-hat's held decay
// -K2 (Y^T Y)_held theta-hat is fast against the interval; there (sim/integrate.cpp) an interval
// goes to BDF, whose restart then costs less than the explicit steps would. When the joint loop
// holds the torque, theta-hat does not act on the plant inside an interval at all: the split
// stepper integrates q, q-dot alone and takes theta-hat (and V-dot's theta-hat part) from the
// held law's closed-form flow, so that nothing stiff and nothing of theta-hat's is in the steps.
#pragma once

#include <memory>
#include <string>

#include <sundials/sundials_matrix.h>

#include "core/held_flow.hpp"
#include "sim/simulate.hpp"

namespace uvs {
namespace detail {

/// What the integrators integrate: x' = f(t, x) (nx numbers) with a quadrature Q' = q(x) and
/// root functions g(x) (n_roots, only crossings from positive to negative count). Callbacks
/// never throw: they return 0, 1 (recoverable: the integrator retries a smaller step) or -1
/// (fatal), the message kept by the problem.
class OdeProblem {
 public:
  virtual int F(double t, const double* x, double* f) = 0;
  virtual int QuadRate(const double* x, double* qdot) = 0;
  virtual int RootFunctions(const double* x, double* g) = 0;
  virtual int Jacobian(const double* x, SUNMatrix J) = 0;  ///< df/dx, nx x nx, dense
  virtual void SolverMessage(const std::string& message) = 0;

 protected:
  ~OdeProblem() = default;
};

/// ERKStep's Butcher tables (ARKODE's built-in ones).
enum class ErkMethod {
  kDormandPrince,  ///< 7 stages, order 5(4), FSAL: the largest stability region of ARKODE's
                   ///< order-5 tables, for the whole state with theta-hat's decay in it
  kZonneveld,      ///< 5 stages, order 4(3), FSAL: for the plant alone (split), where nothing
                   ///< stiff is left and one step per 2 ms interval costs 6 right-hand sides
                   ///< against Dormand-Prince's 8 at the same tolerance
};

struct StepperSettings {
  int nx = 0, n_roots = 0;
  double rtol = 1e-8, atol = 1e-10;
  bool exact_jacobian = true;  ///< BDF: the problem's Jacobian, else CVODE's difference quotients
  /// BDF: > 0 solves the Newton systems by the Schur complement over the entries from this
  /// index on (least squares' P, spec §13: sim/schur_solver.hpp); 0: CVODE's dense solver.
  int schur_block = 0;
  ErkMethod erk = ErkMethod::kDormandPrince;  ///< rk (and split's inner stepper)
};

/// Return values of Stepper::Step besides the integrators' negative failure flags (CVODE's and
/// ARKODE's success codes have the same values).
constexpr int kStepTaken = 0, kStopTimeReached = 1, kRootFound = 2;

class Stepper {
 public:
  virtual ~Stepper() = default;
  /// One internal step towards t_stop, never beyond it: kStepTaken, kStopTimeReached,
  /// kRootFound or a negative flag; *t the time reached.
  virtual int Step(double t_stop, double* t) = 0;
  virtual void SetStopTime(double t_stop) = 0;
  /// The right-hand side jumped at t (the held terms changed): go on from state x (nx; y()
  /// itself, or another integrator's) and quadrature Q at t.
  virtual void Restart(double t, const double* x, double Q) = 0;
  virtual double* y() = 0;  ///< the state at the time reached, nx numbers (writable)
  virtual double Q() = 0;   ///< the quadrature at the time reached
  /// The dense output inside the last step: the state into x (nx), the quadrature into *Q.
  virtual void Dense(double t, double* x, double* Q) = 0;
  virtual void SetQ(double Q) = 0;  ///< with y(): the state a run ends in (stop on convergence)
  virtual void RootsFound(int* found) = 0;  ///< n_roots flags after kRootFound
  virtual void AddStats(SolverStats* stats) = 0;  ///< the counts since the last call
  virtual std::string FlagName(int flag) const = 0;
  virtual const char* Name() const = 0;  ///< "bdf" or "rk"
};

/// theta-hat's exact flow after a restart, for the split stepper (the torque-held sampled mode).
class HeldFlowSource {
 public:
  /// The flow from theta_hat0 (12) under the terms held from now until the next jump; false
  /// when there is none of that form (least squares).
  virtual bool FlowFrom(const double* theta_hat0, HeldFlow* flow) = 0;

 protected:
  ~HeldFlowSource() = default;
};

/// CVODES, BDF with Newton iterations on a dense matrix; restarted (CVodeReInit) at every jump.
std::unique_ptr<Stepper> MakeBdfStepper(OdeProblem* problem, const StepperSettings& s, double t0,
                                        const double* x0, double Q0);
/// ARKODE ERKStep, Dormand-Prince 5(4). The quadrature is one more component under the same
/// error control; ERKStepReset at every jump keeps the step size.
std::unique_ptr<Stepper> MakeErkStepper(OdeProblem* problem, const StepperSettings& s, double t0,
                                       const double* x0, double Q0);

/// The torque-held sampled mode (spec §11): ERKStep on `plant`, the robot alone under the held
/// torque (x = q, q-dot: 2n = s.nx - 12 numbers; its QuadRate is V-dot's plant part), and
/// theta-hat from the flow `flows` gives at each restart. The stepper's state is the whole x
/// (2n + 12) and its quadrature adds residual_weight times the flow's residual integral (V-dot's
/// theta-hat part, -K1 K2 |Y theta-hat|^2). theta-hat is no state of the integrator: its
/// stiffness and its error estimate stay out of the step size.
std::unique_ptr<Stepper> MakeSplitStepper(OdeProblem* plant, HeldFlowSource* flows, const StepperSettings& s,
                                          double residual_weight, double t0, const double* x0, double Q0);

}  // namespace detail
}  // namespace uvs
