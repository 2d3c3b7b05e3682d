#include "sim/plant.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "sim/cvode_util.hpp"

namespace uvs {

using namespace cvode;

bool PlantOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (!(rtol >= 1e-14 && rtol <= 1e-2)) return fail("rtol must be in [1e-14, 1e-2]");
  if (!(atol > 0 && atol <= 1e-2)) return fail("atol must be in (0, 1e-2]");
  if (max_steps < 1) return fail("max_steps must be >= 1");
  return true;
}

struct PlantSimulator::Impl {
  const RobotModel& robot;
  const Features& features;
  Vector12d theta;
  int n;
  double t = 0.0;
  VectorNd q, dq, tau;
  RobotData<double> rd;
  std::string message;
  ContextPtr ctx;
  VectorPtr y;
  MatrixPtr A;
  SolverPtr LS;
  CvodePtr mem;
  bool started = false;

  Impl(const RobotModel& r, const Features& f, const Vector12d& th) : robot(r), features(f), theta(th), n(r.n()) {}

  static int Rhs(realtype, N_Vector y, N_Vector ydot, void* user) {
    auto* self = static_cast<Impl*>(user);
    const double* x = N_VGetArrayPointer(y);
    double* f = N_VGetArrayPointer(ydot);
    if (!Eigen::Map<const Eigen::VectorXd>(x, 2 * self->n).allFinite()) {
      self->message = "non-finite state";
      return 1;
    }
    PlantRate(self->robot, x, self->tau, &self->rd, f);
    return 0;
  }
  static void ErrorHandler(int, const char* module, const char* function, char* msg, void* user) {
    static_cast<Impl*>(user)->message = std::string(module) + "/" + function + ": " + msg;
  }
};

PlantSimulator::PlantSimulator(const RobotModel& robot, const Features& features, const Vector12d& theta,
                               const VectorNd& q0, const VectorNd& dq0, const PlantOptions& options)
    : impl_(std::make_unique<Impl>(robot, features, theta)) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("PlantOptions: " + why);
  const int n = robot.n();
  if (q0.size() != n || dq0.size() != n)
    throw std::invalid_argument("PlantSimulator: q0 and dq0 need " + std::to_string(n) + " values");
  Impl& m = *impl_;
  m.q = q0;
  m.dq = dq0;
  m.tau = VectorNd::Zero(n);
  m.ctx = MakeContext();
  m.y.reset(N_VNew_Serial(2 * n, *m.ctx));
  if (!m.y) throw SolverError("N_VNew_Serial failed");
  double* yv = N_VGetArrayPointer(m.y.get());
  for (int i = 0; i < n; ++i) {
    yv[i] = q0(i);
    yv[n + i] = dq0(i);
  }
  m.A.reset(SUNDenseMatrix(2 * n, 2 * n, *m.ctx));
  m.LS.reset(SUNLinSol_Dense(m.y.get(), m.A.get(), *m.ctx));
  m.mem.reset(CVodeCreate(CV_BDF, *m.ctx));
  if (!m.A || !m.LS || !m.mem) throw SolverError("creating the CVODE solver failed");
  void* cv = m.mem.get();
  Check(CVodeSetErrHandlerFn(cv, Impl::ErrorHandler, &m), "CVodeSetErrHandlerFn");
  Check(CVodeInit(cv, Impl::Rhs, 0.0, m.y.get()), "CVodeInit");
  Check(CVodeSetUserData(cv, &m), "CVodeSetUserData");
  Check(CVodeSStolerances(cv, options.rtol, options.atol), "CVodeSStolerances");
  Check(CVodeSetLinearSolver(cv, m.LS.get(), m.A.get()), "CVodeSetLinearSolver");
  Check(CVodeSetMaxNumSteps(cv, options.max_steps), "CVodeSetMaxNumSteps");
}

PlantSimulator::~PlantSimulator() = default;

PlantStatus PlantSimulator::Step(const VectorNd& tau, double dt) {
  Impl& m = *impl_;
  if (tau.size() != m.n || !tau.allFinite() || !(dt > 0) || !std::isfinite(dt)) {
    m.message = "Step: tau needs " + std::to_string(m.n) + " finite values and dt > 0";
    return PlantStatus::kFailed;
  }
  m.tau = tau;
  void* cv = m.mem.get();
  try {
    // The torque jumps at every call: a restart, so that no step straddles the jump.
    if (m.started) Check(CVodeReInit(cv, m.t, m.y.get()), "CVodeReInit");
    m.started = true;
    const double t_end = m.t + dt;
    Check(CVodeSetStopTime(cv, t_end), "CVodeSetStopTime");
    double t_reached = m.t;
    const int flag = CVode(cv, t_end, m.y.get(), &t_reached, CV_NORMAL);
    const double* yv = N_VGetArrayPointer(m.y.get());
    m.q = Eigen::Map<const Eigen::VectorXd>(yv, m.n);
    m.dq = Eigen::Map<const Eigen::VectorXd>(yv + m.n, m.n);
    m.t = t_reached;
    if (flag < 0) {
      m.message = "CVODE flag " + std::to_string(flag) + " at t = " + std::to_string(t_reached) + " s: " + m.message;
      return PlantStatus::kFailed;
    }
    m.t = t_end;  // CV_TSTOP_RETURN lands on t_end up to round-off
  } catch (const SolverError& e) {
    m.message = e.what();
    return PlantStatus::kFailed;
  }
  return PlantStatus::kOk;
}

double PlantSimulator::t() const { return impl_->t; }
const VectorNd& PlantSimulator::q() const { return impl_->q; }
const VectorNd& PlantSimulator::dq() const { return impl_->dq; }
Image PlantSimulator::Camera() const {
  return ProjectFeatures(impl_->robot, impl_->features, impl_->theta, impl_->q);
}
const std::string& PlantSimulator::message() const { return impl_->message; }

}  // namespace uvs
