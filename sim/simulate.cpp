#include "sim/simulate.hpp"

#include <array>
#include <chrono>
#include <cstdlib>
#include <limits>
#include <cmath>
#include <deque>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <ceres/jet.h>
#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "core/format.hpp"
#include "sim/noise.hpp"

namespace uvs {
namespace {

// ---------------------------------------------------------------------------------------------
// RAII for every SUNDIALS object, and flag checks that throw (caught in Simulate, turned into
// status "failed"; never thrown through a CVODE callback).

struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void Check(int flag, const char* what) {
  if (flag < 0) throw SolverError(std::string(what) + " returned " + std::to_string(flag));
}

struct ContextDeleter {
  void operator()(SUNContext* c) const {
    SUNContext_Free(c);
    delete c;
  }
};
struct VectorDeleter {
  void operator()(_generic_N_Vector* v) const { N_VDestroy(v); }
};
struct MatrixDeleter {
  void operator()(_generic_SUNMatrix* m) const { SUNMatDestroy(m); }
};
struct SolverDeleter {
  void operator()(_generic_SUNLinearSolver* s) const { SUNLinSolFree(s); }
};
struct CvodeDeleter {
  void operator()(void* mem) const { CVodeFree(&mem); }
};

using ContextPtr = std::unique_ptr<SUNContext, ContextDeleter>;
using VectorPtr = std::unique_ptr<_generic_N_Vector, VectorDeleter>;
using MatrixPtr = std::unique_ptr<_generic_SUNMatrix, MatrixDeleter>;
using SolverPtr = std::unique_ptr<_generic_SUNLinearSolver, SolverDeleter>;
using CvodePtr = std::unique_ptr<void, CvodeDeleter>;

ContextPtr MakeContext() {
  auto* c = new SUNContext(nullptr);
  if (SUNContext_Create(nullptr, c) != 0) {
    delete c;
    throw SolverError("SUNContext_Create failed");
  }
  return ContextPtr(c);
}

// ---------------------------------------------------------------------------------------------
// The exact Jacobian: forward-mode AD of ClosedLoopRhs with N = 2n + 12 derivative slots.

class JacobianEvaluator {
 public:
  virtual ~JacobianEvaluator() = default;
  virtual void Evaluate(const Plant& plant, const Controller& ctrl, const HeldTerms& held,
                        const double* x, SUNMatrix J) = 0;
};

template <int N> class JetJacobian final : public JacobianEvaluator {
 public:
  using Jet = ceres::Jet<double, N>;
  void Evaluate(const Plant& plant, const Controller& ctrl, const HeldTerms& held, const double* x,
                SUNMatrix J) override {
    for (int i = 0; i < N; ++i) xj_[i] = Jet(x[i], i);
    ClosedLoopRhs(plant, ctrl, held, xj_, fj_, &ws_);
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

std::string Fmt(double v, int prec = 6) { return FormatSig(v, prec); }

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

// ---------------------------------------------------------------------------------------------

class Simulator {
 public:
  Simulator(const SimulationOptions& options, const Scenario& s)
      : opt_(options), sc_(s), n_(s.robot.n()), p_(s.features.p()), nx_(2 * n_ + kThetaSize),
        noise_(s.noise.seed), history_(HistoryCapacity(s.adaptation), s.features.p()) {
    plant_.robot = &sc_.robot;
    plant_.features = &sc_.features;
    plant_.theta = sc_.camera.Theta();
    ctrl_.robot = &sc_.robot;
    ctrl_.features = &sc_.features;
    ctrl_.xi_d = ProjectFeatures(sc_.robot, sc_.features, plant_.theta, sc_.task.desired_q).xi;
    ctrl_.gains = sc_.gains;
    ctrl_.variant = opt_.law;
    if (opt_.law == LawVariant::kTorqueFromTrueTheta) ctrl_.theta_for_torque = plant_.theta;
    sampled_ = sc_.sim.mode == SimMode::kSampled;
    Ts_ = sc_.sim.sample_period;
    Tj_ = sampled_ ? sc_.sim.joint_period : 0.0;
    held_.W = MatN12<double>::Zero(n_, kThetaSize);
    held_.tau = VectorNd::Zero(n_);
    held_.dq = VectorNd::Zero(n_);
    held_.image = sampled_;
    held_.torque = sampled_ && Tj_ > 0.0;
    has_image_ = sc_.camera.has_image_size;
    n_roots_ = p_ * (has_image_ ? 5 : 1);
  }

  void Run(SimulationResult* result);

 private:
  // CVODE callbacks: never throw; recoverable (1) or fatal (-1) with the message kept.
  static int Rhs(realtype t, N_Vector y, N_Vector ydot, void* user);
  static int Jac(realtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* user, N_Vector, N_Vector,
                 N_Vector);
  static int Roots(realtype t, N_Vector y, realtype* g, void* user);
  static int Quad(realtype t, N_Vector y, N_Vector qdot, void* user);
  static void ErrorHandler(int code, const char* module, const char* function, char* msg, void* user);

  double ErrorPx(const double* x);  // max_i |xi_i - xi_d,i| under the true camera
  double Track(const double* x);    // updates the run's extremes; returns ErrorPx
  // Updates max |tau_j| and |qdot_j| with state x; |tau| at x into *tau_abs.
  void TrackJoints(const double* x, VectorNd* tau_abs = nullptr);
  // Joint peaks inside the last step (t_prev, t) from the dense output (see the definition),
  // for steps whose start or end |tau| (f_start, f_end) is near a joint's running maximum.
  bool NearJointPeak(const VectorNd& tau_abs) const;
  void RefineJointPeaks(void* cv, double t_prev, double t, const VectorNd& f_start,
                        const VectorNd& f_end, N_Vector work);
  void ProcessInstants(double t, const double* x, bool first);
  void FormImageTerms(const Measurement& m);
  void Capture(double t, const double* x, double Q);
  void Derive(SimulationResult* result);

  const SimulationOptions& opt_;
  const Scenario& sc_;
  const int n_, p_, nx_;
  Plant plant_;
  Controller ctrl_;
  HeldTerms held_;
  LoopWorkspace<double> ws_;
  std::unique_ptr<JacobianEvaluator> jac_;
  bool sampled_ = false, has_image_ = false;
  double Ts_ = 0.0, Tj_ = 0.0;
  int n_roots_ = 0;
  std::string rhs_message_, cvode_message_;
  bool rhs_nonfinite_ = false;

  // sampled-data state
  PixelNoise noise_;
  long k_cam_ = 0, k_joint_ = 0, k_record_ = 0;
  std::deque<Measurement> delay_line_;
  bool have_measurement_ = false;
  Measurement in_force_;            // the measurement the held image terms were formed from
  Matrix12d YtY_current_ = Matrix12d::Zero();  // current rows of the held measurement
  VectorNd q_prev_joint_;
  SampleHistory history_;
  HistoryLog history_log_;  // every sample ever kept (history.csv)
  HistoryChange change_;

  std::vector<RawRow> rows_;
  double max_error_ = 0.0;
  VectorNd max_abs_tau_, max_abs_dq_;
  VectorNd tau_abs_last_;           // |tau| at the last Track (the start of the next step)
  double min_depth_ = std::numeric_limits<double>::infinity();
  double min_margin_ = std::numeric_limits<double>::infinity();
};

int Simulator::Rhs(realtype, N_Vector y, N_Vector ydot, void* user) {
  auto* self = static_cast<Simulator*>(user);
  try {
    const double* x = N_VGetArrayPointer(y);
    double* f = N_VGetArrayPointer(ydot);
    for (int i = 0; i < self->nx_; ++i) {
      if (!std::isfinite(x[i])) {
        self->rhs_message_ = "non-finite state";
        self->rhs_nonfinite_ = true;
        return 1;
      }
    }
    ClosedLoopRhs(self->plant_, self->ctrl_, self->held_, x, f, &self->ws_);
    for (int i = 0; i < self->nx_; ++i) {
      if (!std::isfinite(f[i])) {
        self->rhs_message_ = "non-finite right-hand side";
        self->rhs_nonfinite_ = true;
        return 1;
      }
    }
    return 0;
  } catch (const std::exception& e) {
    self->rhs_message_ = e.what();
    return -1;
  }
}

int Simulator::Jac(realtype, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector,
                   N_Vector) {
  auto* self = static_cast<Simulator*>(user);
  try {
    self->jac_->Evaluate(self->plant_, self->ctrl_, self->held_, N_VGetArrayPointer(y), J);
    return 0;
  } catch (const std::exception& e) {
    self->rhs_message_ = e.what();
    return -1;
  }
}

int Simulator::Roots(realtype, N_Vector y, realtype* g, void* user) {
  auto* self = static_cast<Simulator*>(user);
  const double* x = N_VGetArrayPointer(y);
  const Image im = ProjectFeatures(self->sc_.robot, self->sc_.features, self->plant_.theta,
                                   Eigen::Map<const Eigen::VectorXd>(x, self->n_));
  for (int i = 0; i < self->p_; ++i) {
    g[i] = im.z(i) - self->opt_.min_depth;
    if (self->has_image_) {
      const double u = im.xi(2 * i), v = im.xi(2 * i + 1);
      g[self->p_ + 4 * i + 0] = u;
      g[self->p_ + 4 * i + 1] = self->sc_.camera.width - u;
      g[self->p_ + 4 * i + 2] = v;
      g[self->p_ + 4 * i + 3] = self->sc_.camera.height - v;
    }
  }
  return 0;
}

int Simulator::Quad(realtype, N_Vector y, N_Vector qdot, void* user) {
  auto* self = static_cast<Simulator*>(user);
  try {
    const double* x = N_VGetArrayPointer(y);
    const Eigen::Map<const Eigen::VectorXd> dq(x + self->n_, self->n_);
    // Vdot expected (spec §7) with the true q-dot and the Y in force.
    N_VGetArrayPointer(qdot)[0] =
        -dq.dot(self->sc_.gains.Kv * dq) -
        self->sc_.gains.K1 * self->sc_.gains.K2 *
            ProjectionResidualSq(self->plant_, self->ctrl_, self->held_, x, &self->ws_);
    return 0;
  } catch (const std::exception& e) {
    self->rhs_message_ = e.what();
    return -1;
  }
}

void Simulator::ErrorHandler(int, const char* module, const char* function, char* msg, void* user) {
  auto* self = static_cast<Simulator*>(user);
  self->cvode_message_ = std::string(module) + "/" + function + ": " + msg;
}

double Simulator::ErrorPx(const double* x) {
  const Image im = ProjectFeatures(sc_.robot, sc_.features, plant_.theta,
                                   Eigen::Map<const Eigen::VectorXd>(x, n_));
  return MaxPointError(im.xi - ctrl_.xi_d);
}

void Simulator::TrackJoints(const double* x, VectorNd* tau_abs) {
  const VectorNd tau = ClosedLoopOutputs(plant_, ctrl_, held_, x, &ws_).tau.cwiseAbs();
  const Eigen::Map<const Eigen::VectorXd> dq(x + n_, n_);
  if (tau_abs) *tau_abs = tau;
  if (max_abs_tau_.size() == 0) {
    max_abs_tau_ = tau;
    max_abs_dq_ = dq.cwiseAbs();
    return;
  }
  max_abs_tau_ = max_abs_tau_.cwiseMax(tau);
  max_abs_dq_ = max_abs_dq_.cwiseMax(dq.cwiseAbs());
}

// A limit on |tau_j| is checked against the run's peak, and the peak of a smooth torque usually
// falls between step ends (there, sampled at step ends only, it read up to 2.5e-6 low on
// thesis-sim2: more than the 1e-6 tune allows). So a step whose start or end is within
// kPeakBand of a joint's running maximum gets a sample at its midpoint from the dense output,
// and where the parabola through start, midpoint and end peaks inside the step, one more at its
// vertex. The band catches a second, slightly higher peak between two lower step ends; steps
// far from every maximum (most, once the motion settles away from its peaks) cost nothing.
constexpr double kPeakBand = 1e-4;

bool Simulator::NearJointPeak(const VectorNd& tau_abs) const {
  if (tau_abs.size() != n_ || max_abs_tau_.size() != n_) return true;
  for (int j = 0; j < n_; ++j)
    if (tau_abs(j) >= (1 - kPeakBand) * max_abs_tau_(j)) return true;
  return false;
}

void Simulator::RefineJointPeaks(void* cv, double t_prev, double t, const VectorNd& f_start,
                                 const VectorNd& f_end, N_Vector work) {
  const double h = t - t_prev;
  if (!(h > 0) || f_start.size() != n_ || f_end.size() != n_) return;
  double* w = N_VGetArrayPointer(work);
  VectorNd f_mid;
  Check(CVodeGetDky(cv, t_prev + 0.5 * h, 0, work), "CVodeGetDky");
  TrackJoints(w, &f_mid);
  for (int j = 0; j < n_; ++j) {
    const double curvature = f_start(j) - 2 * f_mid(j) + f_end(j);
    if (!(curvature < 0)) continue;
    const double offset = 0.5 * (f_start(j) - f_end(j)) / curvature;  // in half steps from the midpoint
    if (!(std::abs(offset) < 1)) continue;
    const double vertex = f_mid(j) - 0.125 * (f_start(j) - f_end(j)) * (f_start(j) - f_end(j)) / curvature;
    if (vertex < (1 - kPeakBand) * max_abs_tau_(j)) continue;  // not a candidate for the peak
    Check(CVodeGetDky(cv, t_prev + 0.5 * h * (1 + offset), 0, work), "CVodeGetDky");
    TrackJoints(w);
  }
}

double Simulator::Track(const double* x) {
  TrackJoints(x, &tau_abs_last_);
  const Image im = ProjectFeatures(sc_.robot, sc_.features, plant_.theta,
                                   Eigen::Map<const Eigen::VectorXd>(x, n_));
  const double e = MaxPointError(im.xi - ctrl_.xi_d);
  for (int i = 0; i < p_; ++i) {
    min_depth_ = std::min(min_depth_, im.z(i));
    if (has_image_) {
      const double u = im.xi(2 * i), v = im.xi(2 * i + 1);
      min_margin_ = std::min({min_margin_, u, sc_.camera.width - u, v, sc_.camera.height - v});
    }
  }
  max_error_ = std::max(max_error_, e);
  return e;
}

void Simulator::FormImageTerms(const Measurement& m) {
  RobotData<double> rd;
  ComputeKinematics(sc_.robot, m.q, &rd);
  FeatureData<double> fd;
  ComputeFeatures(sc_.features, rd, &fd);
  held_.W = Regressor(fd, m.xi, ctrl_.xi_d, ctrl_.gains.Kp, ctrl_.BarWeight());
  YtY_current_.setZero();
  for (int i = 0; i < p_; ++i) {
    const Mat2x12<double> Y = ProjectionRegressor<double>(fd.x[i], m.xi.segment<2>(2 * i));
    YtY_current_.noalias() += Y.transpose() * Y;
  }
  in_force_ = m;
  have_measurement_ = true;
}

// The instants of both clocks and of recording at time t (spec §8, §11). Camera before
// joint loop, so a joint instant that coincides with a camera instant uses the new W.
void Simulator::ProcessInstants(double t, const double* x, bool first) {
  const double eps = 1e-9 * std::max(1.0, t);
  const Eigen::Map<const Eigen::VectorXd> X(x, nx_);
  const VectorNd q = X.head(n_), dq = X.segment(n_, n_);
  const Vector12d theta_hat = X.tail<kThetaSize>();
  const bool recorded = sc_.adaptation.history == HistoryMode::kRecorded;
  bool history_changed = false;

  if (sampled_ && std::abs(t - k_cam_ * Ts_) <= eps) {
    ++k_cam_;
    // The camera: the true image, then noise (u1, v1, u2, ...), then rounding.
    Measurement m;
    m.q = q;
    m.xi = ProjectFeatures(sc_.robot, sc_.features, plant_.theta, q).xi;
    if (sc_.noise.pixel_sigma > 0.0)
      for (int i = 0; i < m.xi.size(); ++i) m.xi(i) += sc_.noise.pixel_sigma * noise_.Normal();
    if (sc_.noise.quantize)
      for (int i = 0; i < m.xi.size(); ++i) m.xi(i) = std::round(m.xi(i));
    delay_line_.push_back(m);
    if (static_cast<int>(delay_line_.size()) > sc_.sim.delay_samples) {
      FormImageTerms(delay_line_.front());
      delay_line_.pop_front();
      // A recording candidate: the camera instant at or after each record time.
      if (recorded && t + eps >= k_record_ * sc_.adaptation.record_period) {
        RobotData<double> rd;
        ComputeKinematics(sc_.robot, in_force_.q, &rd);
        FeatureData<double> fd;
        ComputeFeatures(sc_.features, rd, &fd);
        history_changed = history_.Offer(t, in_force_.q, fd, in_force_.xi, &change_);
        history_log_.Record(change_, t, in_force_.q, fd, in_force_.xi);
        while (k_record_ * sc_.adaptation.record_period <= t + eps) ++k_record_;
      }
    }
  }
  if (!sampled_ && recorded && std::abs(t - k_record_ * sc_.adaptation.record_period) <= eps) {
    ++k_record_;
    RobotData<double> rd;
    ComputeKinematics(sc_.robot, q, &rd);
    FeatureData<double> fd;
    ComputeFeatures(sc_.features, rd, &fd);
    const Eigen::VectorXd xi = ProjectFeatures(sc_.robot, sc_.features, plant_.theta, q).xi;
    history_changed = history_.Offer(t, q, fd, xi, &change_);
    history_log_.Record(change_, t, q, fd, xi);
  }
  if (history_changed || first) ctrl_.YtY_history = history_.YtY();
  if (sampled_) held_.YtY = (have_measurement_ ? YtY_current_ : Matrix12d::Zero()) + ctrl_.YtY_history;

  if (held_.torque && std::abs(t - k_joint_ * Tj_) <= eps) {
    VectorNd dq_j = dq;
    if (sc_.sim.velocity == VelocitySource::kDifference)
      dq_j = k_joint_ == 0 ? VectorNd::Zero(n_) : VectorNd((q - q_prev_joint_) / Tj_);
    q_prev_joint_ = q;
    ++k_joint_;
    // The joint loop's torque from its own q, q-dot and theta-hat, with the held W.
    HeldTerms now = held_;
    now.torque = false;
    ComputeKinematics(sc_.robot, q, &ws_.robot);
    ComputeDynamics(sc_.robot, &ws_.robot);
    MatN12<double> W(n_, kThetaSize);
    Vector12d YtY_theta;
    LoopTerms<double> terms;
    VectorNd unused(n_);
    ControlTerms(plant_, ctrl_, now, dq_j, theta_hat, &ws_, &W, &YtY_theta, &terms, &unused);
    held_.tau = terms.tau;
    held_.dq = dq_j;
  }
}

void Simulator::Capture(double t, const double* x, double Q) {
  if (!opt_.record_trajectory) return;
  const LoopTerms<double> terms = ClosedLoopOutputs(plant_, ctrl_, held_, x, &ws_);
  if (!rows_.empty() && std::abs(rows_.back().t - t) <= 1e-12 * std::max(1.0, t)) rows_.pop_back();
  RawRow r;
  r.t = t;
  r.x = Eigen::Map<const Eigen::VectorXd>(x, nx_);
  r.tau = terms.tau;
  r.Ytheta_sq = terms.Ytheta_sq;
  r.Q = Q;
  if (sampled_ && have_measurement_) r.measured = in_force_.xi;
  rows_.push_back(std::move(r));
}

void Simulator::Run(SimulationResult* result) {
  SimulationSummary& sum = result->summary;
  const SimSpec& spec = sc_.sim;
  const double T = spec.duration;
  jac_ = MakeJacobian(n_);

  Eigen::VectorXd x0(nx_);
  x0 << sc_.task.q0, sc_.task.dq0, sc_.estimate.Theta();
  result->theta_true = plant_.theta;
  result->theta_hat0 = sc_.estimate.Theta();
  if (sc_.adaptation.history == HistoryMode::kOffline) {
    for (const ImageSample& smp : sc_.adaptation.samples) {
      RobotData<double> rd;
      ComputeKinematics(sc_.robot, smp.q, &rd);
      FeatureData<double> fd;
      ComputeFeatures(sc_.features, rd, &fd);
      history_.Add(smp.t, smp.q, fd, smp.pixels, &change_);
      history_log_.Record(change_, smp.t, smp.q, fd, smp.pixels);
    }
  }

  ContextPtr ctx = MakeContext();
  VectorPtr y(N_VNew_Serial(nx_, *ctx));
  VectorPtr yQ(N_VNew_Serial(1, *ctx));
  VectorPtr ytmp(N_VNew_Serial(nx_, *ctx));
  VectorPtr yQtmp(N_VNew_Serial(1, *ctx));
  if (!y || !yQ || !ytmp || !yQtmp) throw SolverError("N_VNew_Serial failed");
  double* yv = N_VGetArrayPointer(y.get());
  for (int i = 0; i < nx_; ++i) yv[i] = x0(i);
  N_VGetArrayPointer(yQ.get())[0] = 0.0;
  MatrixPtr A(SUNDenseMatrix(nx_, nx_, *ctx));
  SolverPtr LS(SUNLinSol_Dense(y.get(), A.get(), *ctx));
  CvodePtr mem(CVodeCreate(CV_BDF, *ctx));
  if (!A || !LS || !mem) throw SolverError("creating the CVODE solver failed");
  void* cv = mem.get();
  Check(CVodeSetErrHandlerFn(cv, ErrorHandler, this), "CVodeSetErrHandlerFn");
  Check(CVodeInit(cv, Rhs, 0.0, y.get()), "CVodeInit");
  Check(CVodeSetUserData(cv, this), "CVodeSetUserData");
  Check(CVodeSStolerances(cv, spec.rtol, spec.atol), "CVodeSStolerances");
  Check(CVodeSetLinearSolver(cv, LS.get(), A.get()), "CVodeSetLinearSolver");
  if (opt_.jacobian == JacobianMode::kAutoDiff) Check(CVodeSetJacFn(cv, Jac), "CVodeSetJacFn");
  Check(CVodeSetMaxNumSteps(cv, 100000), "CVodeSetMaxNumSteps");
  Check(CVodeQuadInit(cv, Quad, yQ.get()), "CVodeQuadInit");
  Check(CVodeRootInit(cv, n_roots_, Roots), "CVodeRootInit");
  std::vector<int> rootdir(n_roots_, -1);  // only leaving: g decreasing through 0
  Check(CVodeSetRootDirection(cv, rootdir.data()), "CVodeSetRootDirection");

  // CVodeReInit zeroes the counters: add them up before every restart.
  auto collect = [&]() {
    long v = 0;
    Check(CVodeGetNumSteps(cv, &v), "CVodeGetNumSteps");
    sum.solver.steps += v;
    Check(CVodeGetNumRhsEvals(cv, &v), "CVodeGetNumRhsEvals");
    sum.solver.rhs_evals += v;
    Check(CVodeGetNumJacEvals(cv, &v), "CVodeGetNumJacEvals");
    sum.solver.jac_evals += v;
    Check(CVodeGetNumErrTestFails(cv, &v), "CVodeGetNumErrTestFails");
    sum.solver.error_test_fails += v;
    Check(CVodeGetNumNonlinSolvConvFails(cv, &v), "CVodeGetNumNonlinSolvConvFails");
    sum.solver.nonlinear_conv_fails += v;
  };
  long steps_taken = 0;

  const auto wall0 = std::chrono::steady_clock::now();
  const double band = spec.converged_px;
  double t = 0.0;
  ProcessInstants(0.0, yv, true);
  Track(yv);
  // Initial checks the integrator's roots cannot see (they only catch a leaving feature).
  {
    const Image im = ProjectFeatures(sc_.robot, sc_.features, plant_.theta, sc_.task.q0);
    for (int i = 0; i < p_ && sum.status == SimulationStatus::kNotRun; ++i) {
      const double u = im.xi(2 * i), v = im.xi(2 * i + 1);
      if (has_image_ && (u < 0 || u > sc_.camera.width || v < 0 || v > sc_.camera.height)) {
        sum.status = SimulationStatus::kStopped;
        sum.reason = "point " + std::to_string(i + 1) + " is outside the image at t = 0 (u = " +
                     Fmt(u) + ", v = " + Fmt(v) + " px)";
      }
    }
  }
  Capture(0.0, yv, 0.0);
  bool inside = ErrorPx(yv) <= band;
  double entered_at = inside ? 0.0 : NAN;
  const long n_out = static_cast<long>(std::floor(T / spec.output_period + 1e-9));
  long k_out = 1;
  bool first_segment = true;

  auto next_instant = [&]() {
    double tn = T;
    if (sampled_) tn = std::min(tn, k_cam_ * Ts_);
    if (held_.torque) tn = std::min(tn, k_joint_ * Tj_);
    if (!sampled_ && sc_.adaptation.history == HistoryMode::kRecorded)
      tn = std::min(tn, k_record_ * sc_.adaptation.record_period);
    return tn;
  };

  // The error crosses the band between two step ends: bisect on the dense output.
  auto locate_crossing = [&](double ta, double tb, bool entering) {
    double* w = N_VGetArrayPointer(ytmp.get());
    while (tb - ta > opt_.convergence_time_tol) {
      const double tm = 0.5 * (ta + tb);
      Check(CVodeGetDky(cv, tm, 0, ytmp.get()), "CVodeGetDky");
      const bool in = ErrorPx(w) <= band;
      if (in == entering) tb = tm; else ta = tm;
    }
    return tb;
  };

  try {
    while (sum.status == SimulationStatus::kNotRun && t < T) {
      const double t_stop = next_instant();
      if (!first_segment) {
        collect();
        Check(CVodeReInit(cv, t, y.get()), "CVodeReInit");
        Check(CVodeQuadReInit(cv, yQ.get()), "CVodeQuadReInit");
        ++sum.solver.restarts;
      }
      first_segment = false;
      Check(CVodeSetStopTime(cv, t_stop), "CVodeSetStopTime");
      bool segment_done = t_stop <= t;
      while (!segment_done && sum.status == SimulationStatus::kNotRun) {
        double t_prev = t;
        const int flag = CVode(cv, t_stop, y.get(), &t, CV_ONE_STEP);
        if (flag < 0) {
          sum.status = rhs_nonfinite_ ? SimulationStatus::kStopped : SimulationStatus::kFailed;
          char* name = CVodeGetReturnFlagName(flag);  // malloc'ed by SUNDIALS
          const std::string flag_name = name ? name : "?";
          free(name);
          sum.reason = std::string(rhs_nonfinite_ ? "stopped: " : "failed: ") + "CVODE flag " +
                       std::to_string(flag) + " (" + flag_name + ") at t = " +
                       Fmt(t) + " s" + (rhs_message_.empty() ? "" : ": " + rhs_message_) +
                       (cvode_message_.empty() ? "" : " [" + cvode_message_ + "]");
          break;
        }
        // The budgets (sim/budget.hpp): a hopeless stiff run ends in a second with the reason.
        if (BudgetExceeded(opt_, sc_, ++steps_taken, sum.solver.restarts, t,
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(),
                           &sum.reason)) {
          sum.status = SimulationStatus::kBudgetExceeded;
          break;
        }
        if (steps_taken > opt_.max_steps) {
          sum.status = SimulationStatus::kFailed;
          sum.reason = "failed: more than " + std::to_string(opt_.max_steps) + " steps by t = " + Fmt(t) + " s";
        }
        bool finite = true;
        for (int i = 0; i < nx_; ++i) finite = finite && std::isfinite(yv[i]);
        if (!finite) {
          sum.status = SimulationStatus::kStopped;
          sum.reason = "stopped: non-finite state at t = " + Fmt(t) + " s";
          break;
        }
        // Output rows strictly inside this step come from the dense output.
        while (k_out <= n_out && k_out * spec.output_period < t - 1e-12 * std::max(1.0, t)) {
          const double to = k_out * spec.output_period;
          Check(CVodeGetDky(cv, to, 0, ytmp.get()), "CVodeGetDky");
          Check(CVodeGetQuadDky(cv, to, 0, yQtmp.get()), "CVodeGetQuadDky");
          Capture(to, N_VGetArrayPointer(ytmp.get()), N_VGetArrayPointer(yQtmp.get())[0]);
          ++k_out;
        }
        double tq;
        Check(CVodeGetQuad(cv, &tq, yQ.get()), "CVodeGetQuad");
        // Convergence bookkeeping and the run's extremes at every step end.
        const VectorNd tau_abs_start = tau_abs_last_;
        const double e = Track(yv);
        if (NearJointPeak(tau_abs_start) || NearJointPeak(tau_abs_last_))
          RefineJointPeaks(cv, t_prev, t, tau_abs_start, tau_abs_last_, ytmp.get());
        if ((e <= band) != inside) {
          const double tc = locate_crossing(t_prev, t, !inside);
          inside = !inside;
          if (inside) entered_at = tc;
          if (inside && spec.stop_on_convergence) {
            Check(CVodeGetDky(cv, tc, 0, ytmp.get()), "CVodeGetDky");
            Check(CVodeGetQuadDky(cv, tc, 0, yQtmp.get()), "CVodeGetQuadDky");
            N_VScale(1.0, ytmp.get(), y.get());
            N_VScale(1.0, yQtmp.get(), yQ.get());
            t = tc;
            sum.status = SimulationStatus::kConverged;
            sum.reason = "converged: inside " + Fmt(band) + " px at t = " + Fmt(tc, 9) +
                         " s (stop_on_convergence)";
            break;
          }
        }
        if (flag == CV_ROOT_RETURN) {
          std::vector<int> found(n_roots_, 0);
          Check(CVodeGetRootInfo(cv, found.data()), "CVodeGetRootInfo");
          for (int r = 0; r < n_roots_; ++r) {
            if (!found[r]) continue;
            sum.status = SimulationStatus::kStopped;
            if (r < p_) {
              sum.reason = "stopped: point " + std::to_string(r + 1) + " reached the minimum depth " +
                           Fmt(opt_.min_depth) + " m at t = " + Fmt(t, 9) + " s";
            } else {
              const int i = (r - p_) / 4, side = (r - p_) % 4;
              const char* where[] = {"u < 0", "u > width", "v < 0", "v > height"};
              sum.reason = "stopped: point " + std::to_string(i + 1) + " left the image (" +
                           where[side] + ") at t = " + Fmt(t, 9) + " s";
            }
            break;
          }
        }
        if (flag == CV_TSTOP_RETURN || t >= t_stop) segment_done = true;
      }
      if (sum.status != SimulationStatus::kNotRun) break;
      t = t_stop;
      ProcessInstants(t, yv, false);
      Track(yv);  // the torque that starts at the instant
      // A row at every camera instant and at output times that fall on the segment end.
      const bool camera_instant = sampled_ && std::abs(t - (k_cam_ - 1) * Ts_) <= 1e-9 * std::max(1.0, t);
      bool output_here = false;
      while (k_out <= n_out && k_out * spec.output_period <= t + 1e-12 * std::max(1.0, t)) {
        output_here = true;
        ++k_out;
      }
      if (camera_instant || output_here || t >= T) Capture(t, yv, N_VGetArrayPointer(yQ.get())[0]);
    }
    collect();
  } catch (const SolverError& e) {
    // What was computed up to here is kept and written.
    sum.status = SimulationStatus::kFailed;
    sum.reason = std::string("failed: ") + e.what() + " at t = " + Fmt(t) + " s" +
                 (cvode_message_.empty() ? "" : " [" + cvode_message_ + "]");
  }
  // The last state: a final row wherever the run ended.
  Capture(t, yv, N_VGetArrayPointer(yQ.get())[0]);
  sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  sum.t_final = t;
  sum.final_error_px = ErrorPx(yv);
  sum.max_error_px = max_error_;
  sum.max_abs_tau = max_abs_tau_;
  sum.max_abs_dq = max_abs_dq_;
  sum.max_torque = max_abs_tau_.size() ? max_abs_tau_.maxCoeff() : 0.0;
  sum.min_depth = min_depth_;
  if (has_image_) sum.min_image_margin_px = min_margin_;
  const Eigen::Map<const Eigen::VectorXd> xf(yv, nx_);
  sum.theta_angle_deg = ThetaAngle(xf.tail<kThetaSize>(), plant_.theta) * 180.0 / M_PI;
  if (inside) sum.convergence_time_s = entered_at;
  if (sum.status == SimulationStatus::kNotRun) {
    if (sum.final_error_px <= band) {
      sum.status = SimulationStatus::kConverged;
      sum.reason = "converged: inside " + Fmt(band) + " px from t = " + Fmt(entered_at, 9) + " s";
    } else {
      sum.status = SimulationStatus::kNotConverged;
      sum.reason = "not converged: " + Fmt(sum.final_error_px, 4) + " px at t = " + Fmt(t) +
                   " s (band " + Fmt(band) + " px)";
    }
  }
  Derive(result);
}

// Derived columns (shared/spec/files.md), computed after the timed loop.
void Simulator::Derive(SimulationResult* result) {
  Table& tab = result->trajectory;
  tab.columns.clear();
  tab.rows.clear();
  auto add = [&](const std::string& base, int count, int from = 1) {
    for (int i = 0; i < count; ++i) tab.columns.push_back(base + std::to_string(i + from));
  };
  tab.columns.push_back("t");
  add("q", n_);
  add("dq", n_);
  add("tau", n_);
  for (int i = 1; i <= p_; ++i) {
    tab.columns.push_back("u" + std::to_string(i));
    tab.columns.push_back("v" + std::to_string(i));
  }
  for (int i = 1; i <= p_; ++i) {
    tab.columns.push_back("eu" + std::to_string(i));
    tab.columns.push_back("ev" + std::to_string(i));
  }
  add("z", p_);
  add("theta", kThetaSize);
  for (const char* c : {"V", "Vdot_expected", "Vdot_integral", "theta_angle", "au_hat", "av_hat",
                        "u0_hat", "v0_hat", "skew_hat"})
    tab.columns.push_back(c);
  if (sampled_) {
    for (int i = 1; i <= p_; ++i) {
      tab.columns.push_back("mu" + std::to_string(i));
      tab.columns.push_back("mv" + std::to_string(i));
    }
  }
  const Gains& g = sc_.gains;
  bool first = true;
  for (const RawRow& r : rows_) {
    std::vector<double> row;
    row.reserve(tab.columns.size());
    row.push_back(r.t);
    const VectorNd q = r.x.head(n_), dq = r.x.segment(n_, n_);
    const Vector12d th = r.x.tail<kThetaSize>();
    for (int i = 0; i < 2 * n_; ++i) row.push_back(r.x(i));
    for (int i = 0; i < n_; ++i) row.push_back(r.tau(i));
    RobotData<double> rd;
    ComputeKinematics(sc_.robot, q, &rd);
    ComputeDynamics(sc_.robot, &rd);
    FeatureData<double> fd;
    ComputeFeatures(sc_.features, rd, &fd);
    const Image im = ImageOf(fd, plant_.theta);
    const Eigen::VectorXd dxi = im.xi - ctrl_.xi_d;
    for (int i = 0; i < 2 * p_; ++i) row.push_back(im.xi(i));
    for (int i = 0; i < 2 * p_; ++i) row.push_back(dxi(i));
    for (int i = 0; i < p_; ++i) row.push_back(im.z(i));
    for (int k = 0; k < kThetaSize; ++k) row.push_back(th(k));
    const double V = LyapunovFunction(rd.H, dq, im.z, dxi, g.Kp, g.K1, plant_.theta, th);
    row.push_back(V);
    row.push_back(-dq.dot(g.Kv * dq) - g.K1 * g.K2 * r.Ytheta_sq);
    row.push_back(r.Q);
    row.push_back(ThetaAngle(th, plant_.theta));
    std::vector<Vector3d> pts(fd.x.begin(), fd.x.begin() + p_);
    const CameraDecomposition dec = DecomposeTheta(th, pts);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (double v : {dec.K.au, dec.K.av, dec.K.u0, dec.K.v0, dec.K.skew}) row.push_back(dec.valid ? v : nan);
    if (sampled_) {
      for (int i = 0; i < 2 * p_; ++i) row.push_back(r.measured.size() ? r.measured(i) : nan);
    }
    if (first) result->summary.V0 = V;
    result->summary.V_final = V;
    first = false;
    tab.rows.push_back(std::move(row));
  }
  if (rows_.empty()) {
    // Not recorded: V at the ends still goes into the summary.
    result->summary.V0 = result->summary.V_final = std::numeric_limits<double>::quiet_NaN();
  }
  result->history = history_log_.samples();
}

}  // namespace

bool SimulationOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* s) {
    if (why) *why = s;
    return false;
  };
  if (max_steps < 1) return fail("max_steps must be >= 1");
  if (max_output_rows < 1) return fail("max_output_rows must be >= 1");
  if (!(max_wall_time >= 0.0) || !std::isfinite(max_wall_time)) return fail("max_wall_time must be >= 0 and finite");
  if (!(min_depth > 0.0)) return fail("min_depth must be > 0");
  if (!(convergence_time_tol > 0.0)) return fail("convergence_time_tol must be > 0");
  return true;
}

const char* ToString(SimulationStatus s) {
  switch (s) {
    case SimulationStatus::kNotRun: return "not_run";
    case SimulationStatus::kConverged: return "converged";
    case SimulationStatus::kNotConverged: return "not_converged";
    case SimulationStatus::kStopped: return "stopped";
    case SimulationStatus::kFailed: return "failed";
    case SimulationStatus::kBudgetExceeded: return "budget_exceeded";
  }
  return "unknown";
}

std::string SimulationSummary::BriefReport() const {
  std::ostringstream os;
  os.precision(4);
  os << ToString(status) << ": error " << final_error_px << " px (max " << max_error_px << ")";
  if (convergence_time_s) os << ", converged at " << *convergence_time_s << " s";
  os << ", |tau| max " << max_torque << " N m, theta angle " << theta_angle_deg << " deg, "
     << solver.steps << " steps, " << solver.rhs_evals << " rhs, " << solver.jac_evals
     << " jac, " << wall_time_s * 1e3 << " ms";
  return os.str();
}

int Table::Column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

void Simulate(const SimulationOptions& options, const Scenario& scenario, SimulationResult* result) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SimulationOptions: " + why);
  *result = SimulationResult{};
  if (const std::optional<RunSizeRefusal> refused = CheckRunSize(options, scenario)) {
    result->summary.status = SimulationStatus::kBudgetExceeded;
    result->summary.reason = "budget_exceeded: refused before the run: " + refused->Message();
    return;
  }
  Simulator sim(options, scenario);
  try {
    sim.Run(result);
  } catch (const SolverError& e) {
    result->summary.status = SimulationStatus::kFailed;
    result->summary.reason = std::string("failed: ") + e.what();
  }
}

}  // namespace uvs
