// The two integrators of sim/stepper.hpp over SUNDIALS: every object has an RAII owner, every
// flag is checked (Check throws SolverError, caught by the Simulator outside any callback), the
// callbacks only forward to the OdeProblem, which never throws.
#include "sim/stepper.hpp"

#include <cstdlib>
#include <vector>

#include <arkode/arkode_erkstep.h>

#include "sim/cvode_util.hpp"
#include "sim/schur_solver.hpp"

namespace uvs {
namespace detail {
namespace {

using namespace cvode;

struct ArkodeDeleter {
  void operator()(void* mem) const { ERKStepFree(&mem); }
};
using ArkodePtr = std::unique_ptr<void, ArkodeDeleter>;

// A return flag's name as SUNDIALS gives it (malloc'ed: freed here).
std::string TakeName(char* name) {
  const std::string s = name ? name : "?";
  free(name);
  return s;
}

// x into y (nx numbers) unless x is y itself: a restart from the integrator's own state.
void CopyState(const double* x, int nx, double* y) {
  if (x != y)
    for (int i = 0; i < nx; ++i) y[i] = x[i];
}

void ErrorHandler(int, const char* module, const char* function, char* msg, void* user) {
  static_cast<OdeProblem*>(user)->SolverMessage(std::string(module) + "/" + function + ": " + msg);
}

// SUNDIALS's counters. A restart may zero them (CVodeReInit does, ARKStepReset does not): what
// was counted before is kept aside, and the integrator's counts are read as differences from
// their values after the restart.
struct Counts {
  long steps = 0, rhs = 0, jac = 0, etf = 0, ncf = 0;
};

class StatsKeeper {
 public:
  void Take(const Counts& now) {  // before a restart or a hand-out
    kept_.steps += now.steps - last_.steps;
    kept_.rhs_evals += now.rhs - last_.rhs;
    kept_.jac_evals += now.jac - last_.jac;
    kept_.error_test_fails += now.etf - last_.etf;
    kept_.nonlinear_conv_fails += now.ncf - last_.ncf;
    last_ = now;
  }
  void Restarted(const Counts& now) { last_ = now; }  // after a restart: its counters
  void HandOut(const Counts& now, SolverStats* st) {
    Take(now);
    st->steps += kept_.steps;
    st->rhs_evals += kept_.rhs_evals;
    st->jac_evals += kept_.jac_evals;
    st->error_test_fails += kept_.error_test_fails;
    st->nonlinear_conv_fails += kept_.nonlinear_conv_fails;
    kept_ = SolverStats{};
  }

 private:
  Counts last_;
  SolverStats kept_;
};

// ---------------------------------------------------------------------------------------------

class BdfStepper final : public Stepper {
 public:
  BdfStepper(OdeProblem* p, const StepperSettings& s, double t0, const double* x0, double Q0)
      : p_(p), nx_(s.nx), ctx_(MakeContext()) {
    y_.reset(N_VNew_Serial(nx_, *ctx_));
    yQ_.reset(N_VNew_Serial(1, *ctx_));
    if (!y_ || !yQ_) throw SolverError("N_VNew_Serial failed");
    for (int i = 0; i < nx_; ++i) N_VGetArrayPointer(y_.get())[i] = x0[i];
    N_VGetArrayPointer(yQ_.get())[0] = Q0;
    A_.reset(SUNDenseMatrix(nx_, nx_, *ctx_));
    LS_.reset(s.schur_block > 0 ? MakeSchurSolver(s.schur_block, *ctx_) : SUNLinSol_Dense(y_.get(), A_.get(), *ctx_));
    mem_.reset(CVodeCreate(CV_BDF, *ctx_));
    if (!A_ || !LS_ || !mem_) throw SolverError("creating the CVODE solver failed");
    void* cv = mem_.get();
    Check(CVodeSetErrHandlerFn(cv, ErrorHandler, p_), "CVodeSetErrHandlerFn");
    Check(CVodeInit(cv, Rhs, t0, y_.get()), "CVodeInit");
    Check(CVodeSetUserData(cv, p_), "CVodeSetUserData");
    Check(CVodeSStolerances(cv, s.rtol, s.atol), "CVodeSStolerances");
    Check(CVodeSetLinearSolver(cv, LS_.get(), A_.get()), "CVodeSetLinearSolver");
    if (s.exact_jacobian) Check(CVodeSetJacFn(cv, Jac), "CVodeSetJacFn");
    Check(CVodeSetMaxNumSteps(cv, 100000), "CVodeSetMaxNumSteps");
    Check(CVodeQuadInit(cv, Quad, yQ_.get()), "CVodeQuadInit");
    if (s.n_roots > 0) {
      Check(CVodeRootInit(cv, s.n_roots, Roots), "CVodeRootInit");
      std::vector<int> rootdir(s.n_roots, -1);  // only leaving: g decreasing through 0
      Check(CVodeSetRootDirection(cv, rootdir.data()), "CVodeSetRootDirection");
    }
    tmp_.reset(N_VNew_Serial(nx_, *ctx_));
    Qtmp_.reset(N_VNew_Serial(1, *ctx_));
    if (!tmp_ || !Qtmp_) throw SolverError("N_VNew_Serial failed");
  }

  int Step(double t_stop, double* t) override {
    const int flag = CVode(mem_.get(), t_stop, y_.get(), t, CV_ONE_STEP);
    if (flag < 0) return flag;
    Check(CVodeGetQuad(mem_.get(), t, yQ_.get()), "CVodeGetQuad");
    return flag == CV_TSTOP_RETURN ? kStopTimeReached : flag == CV_ROOT_RETURN ? kRootFound : kStepTaken;
  }
  void SetStopTime(double t_stop) override { Check(CVodeSetStopTime(mem_.get(), t_stop), "CVodeSetStopTime"); }
  void Restart(double t, const double* x, double Q) override {
    CopyState(x, nx_, N_VGetArrayPointer(y_.get()));
    N_VGetArrayPointer(yQ_.get())[0] = Q;
    stats_.Take(Read());
    Check(CVodeReInit(mem_.get(), t, y_.get()), "CVodeReInit");
    Check(CVodeQuadReInit(mem_.get(), yQ_.get()), "CVodeQuadReInit");
    // Every count starts again from 0: the integrator's here, the linear solver's (Jacobians)
    // at the next step, so they cannot be read now.
    stats_.Restarted(Counts{});
  }
  double* y() override { return N_VGetArrayPointer(y_.get()); }
  double Q() override { return N_VGetArrayPointer(yQ_.get())[0]; }
  void Dense(double t, double* x, double* Q) override {
    Check(CVodeGetDky(mem_.get(), t, 0, tmp_.get()), "CVodeGetDky");
    const double* w = N_VGetArrayPointer(tmp_.get());
    for (int i = 0; i < nx_; ++i) x[i] = w[i];
    if (Q) {
      Check(CVodeGetQuadDky(mem_.get(), t, 0, Qtmp_.get()), "CVodeGetQuadDky");
      *Q = N_VGetArrayPointer(Qtmp_.get())[0];
    }
  }
  void SetQ(double Q) override { N_VGetArrayPointer(yQ_.get())[0] = Q; }
  void RootsFound(int* found) override { Check(CVodeGetRootInfo(mem_.get(), found), "CVodeGetRootInfo"); }
  void AddStats(SolverStats* st) override { stats_.HandOut(Read(), st); }
  std::string FlagName(int flag) const override { return TakeName(CVodeGetReturnFlagName(flag)); }
  const char* Name() const override { return "bdf"; }

 private:
  static int Rhs(realtype t, N_Vector y, N_Vector ydot, void* user) {
    return static_cast<OdeProblem*>(user)->F(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  }
  static int Jac(realtype, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
    return static_cast<OdeProblem*>(user)->Jacobian(N_VGetArrayPointer(y), J);
  }
  static int Roots(realtype, N_Vector y, realtype* g, void* user) {
    return static_cast<OdeProblem*>(user)->RootFunctions(N_VGetArrayPointer(y), g);
  }
  static int Quad(realtype, N_Vector y, N_Vector qdot, void* user) {
    return static_cast<OdeProblem*>(user)->QuadRate(N_VGetArrayPointer(y), N_VGetArrayPointer(qdot));
  }
  Counts Read() const {
    Counts c;
    void* cv = mem_.get();
    Check(CVodeGetNumSteps(cv, &c.steps), "CVodeGetNumSteps");
    Check(CVodeGetNumRhsEvals(cv, &c.rhs), "CVodeGetNumRhsEvals");
    Check(CVodeGetNumJacEvals(cv, &c.jac), "CVodeGetNumJacEvals");
    Check(CVodeGetNumErrTestFails(cv, &c.etf), "CVodeGetNumErrTestFails");
    Check(CVodeGetNumNonlinSolvConvFails(cv, &c.ncf), "CVodeGetNumNonlinSolvConvFails");
    return c;
  }

  OdeProblem* p_;
  int nx_;
  ContextPtr ctx_;
  VectorPtr y_, yQ_, tmp_, Qtmp_;
  MatrixPtr A_;
  SolverPtr LS_;
  CvodePtr mem_;
  StatsKeeper stats_;
};

// ---------------------------------------------------------------------------------------------

// The state is (x, Q): the quadrature as component nx, under the same error control (it is
// V's integral, of V's magnitude: rtol governs it as it governs V).
class ErkStepper final : public Stepper {
 public:
  ErkStepper(OdeProblem* p, const StepperSettings& s, double t0, const double* x0, double Q0)
      : p_(p), nx_(s.nx), ctx_(MakeContext()) {
    y_.reset(N_VNew_Serial(nx_ + 1, *ctx_));
    tmp_.reset(N_VNew_Serial(nx_ + 1, *ctx_));
    if (!y_ || !tmp_) throw SolverError("N_VNew_Serial failed");
    // The stage combinations in one pass each (ERKStep's clones of y inherit it): on 2n + 13
    // numbers the per-call overhead is what counts.
    Check(N_VEnableFusedOps_Serial(y_.get(), SUNTRUE), "N_VEnableFusedOps_Serial");
    Load(x0, Q0);
    mem_.reset(ERKStepCreate(Rhs, t0, y_.get(), *ctx_));
    if (!mem_) throw SolverError("ERKStepCreate failed");
    void* ark = mem_.get();
    Check(ERKStepSetErrHandlerFn(ark, ErrorHandler, p_), "ERKStepSetErrHandlerFn");
    Check(ERKStepSetUserData(ark, this), "ERKStepSetUserData");
    Check(ERKStepSStolerances(ark, s.rtol, s.atol), "ERKStepSStolerances");
    Check(ERKStepSetTableNum(ark, s.erk == ErkMethod::kZonneveld ? ARKODE_ZONNEVELD_5_3_4 : ARKODE_DORMAND_PRINCE_7_4_5),
          "ERKStepSetTableNum");
    Check(ERKStepSetMaxNumSteps(ark, 100000), "ERKStepSetMaxNumSteps");
    if (s.n_roots > 0) {
      Check(ERKStepRootInit(ark, s.n_roots, Roots), "ERKStepRootInit");
      std::vector<int> rootdir(s.n_roots, -1);  // only leaving: g decreasing through 0
      Check(ERKStepSetRootDirection(ark, rootdir.data()), "ERKStepSetRootDirection");
      Check(ERKStepSetNoInactiveRootWarn(ark), "ERKStepSetNoInactiveRootWarn");
    }
  }

  int Step(double t_stop, double* t) override {
    const int flag = ERKStepEvolve(mem_.get(), t_stop, y_.get(), t, ARK_ONE_STEP);
    if (flag < 0) return flag;
    return flag == ARK_TSTOP_RETURN ? kStopTimeReached : flag == ARK_ROOT_RETURN ? kRootFound : kStepTaken;
  }
  void SetStopTime(double t_stop) override { Check(ERKStepSetStopTime(mem_.get(), t_stop), "ERKStepSetStopTime"); }
  void Restart(double t, const double* x, double Q) override {
    Load(x, Q);
    stats_.Take(Read());
    Check(ERKStepReset(mem_.get(), t, y_.get()), "ERKStepReset");  // keeps the step size
    stats_.Restarted(Read());
  }
  double* y() override { return N_VGetArrayPointer(y_.get()); }
  double Q() override { return N_VGetArrayPointer(y_.get())[nx_]; }
  void Dense(double t, double* x, double* Q) override {
    Check(ERKStepGetDky(mem_.get(), t, 0, tmp_.get()), "ERKStepGetDky");
    const double* w = N_VGetArrayPointer(tmp_.get());
    for (int i = 0; i < nx_; ++i) x[i] = w[i];
    if (Q) *Q = w[nx_];
  }
  void SetQ(double Q) override { N_VGetArrayPointer(y_.get())[nx_] = Q; }
  void RootsFound(int* found) override { Check(ERKStepGetRootInfo(mem_.get(), found), "ERKStepGetRootInfo"); }
  void AddStats(SolverStats* st) override { stats_.HandOut(Read(), st); }
  std::string FlagName(int flag) const override { return TakeName(ERKStepGetReturnFlagName(flag)); }
  const char* Name() const override { return "rk"; }

 private:
  void Load(const double* x, double Q) {
    CopyState(x, nx_, N_VGetArrayPointer(y_.get()));
    N_VGetArrayPointer(y_.get())[nx_] = Q;
  }
  static int Rhs(realtype t, N_Vector y, N_Vector ydot, void* user) {
    auto* self = static_cast<ErkStepper*>(user);
    const double* x = N_VGetArrayPointer(y);
    double* f = N_VGetArrayPointer(ydot);
    const int flag = self->p_->F(t, x, f);
    if (flag != 0) return flag;
    return self->p_->QuadRate(x, f + self->nx_);
  }
  static int Roots(realtype, N_Vector y, realtype* g, void* user) {
    return static_cast<ErkStepper*>(user)->p_->RootFunctions(N_VGetArrayPointer(y), g);
  }
  Counts Read() const {
    Counts c;
    Check(ERKStepGetNumSteps(mem_.get(), &c.steps), "ERKStepGetNumSteps");
    Check(ERKStepGetNumRhsEvals(mem_.get(), &c.rhs), "ERKStepGetNumRhsEvals");
    Check(ERKStepGetNumErrTestFails(mem_.get(), &c.etf), "ERKStepGetNumErrTestFails");
    return c;
  }

  OdeProblem* p_;
  int nx_;
  ContextPtr ctx_;
  VectorPtr y_, tmp_;
  ArkodePtr mem_;
  StatsKeeper stats_;
};

}  // namespace

std::unique_ptr<Stepper> MakeBdfStepper(OdeProblem* p, const StepperSettings& s, double t0,
                                        const double* x0, double Q0) {
  return std::make_unique<BdfStepper>(p, s, t0, x0, Q0);
}

std::unique_ptr<Stepper> MakeErkStepper(OdeProblem* p, const StepperSettings& s, double t0,
                                       const double* x0, double Q0) {
  return std::make_unique<ErkStepper>(p, s, t0, x0, Q0);
}

}  // namespace detail
}  // namespace uvs
