// The certified region (issue 5): c* = min of the image term E(q) = 1/2 sum z_i dxi^T Kp dxi
// over configurations where a feature touches the image border (with a margin) or a depth
// equals the minimum (each constraint surface alone, all depths above the minimum: a superset
// of the safe set's boundary, so c* can only come out lower, the certificate more cautious), by Ipopt (TNLP, exact gradients by forward AD) from a seeded multi-start.
// V_lambda = KE + lambda E + 1/2 K1 |lambda theta - theta-hat|^2 never increases and is at
// least lambda E, so V_lambda(x0) < lambda c* keeps every trajectory from x0 off the boundary.
// Numerical, not rigorous: a local search only bounds c* from above.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <IpIpoptApplication.hpp>
#include <IpIpoptData.hpp>
#include <IpTNLP.hpp>
#include <ceres/jet.h>

#include "verify/verify.hpp"

namespace uvs {
namespace {

// E(q) and the constraint values g(q) >= 0, 5 per point: u - m, W - m - u, v - m, H - m - v,
// z - z_min; templated so that Jets give exact gradients.
struct Evaluator {
  const Scenario* s;
  Vector12d theta;
  Eigen::VectorXd xi_d;
  double margin, min_depth;
  int p;

  template <class S> void Eval(const S* q, S* E, S* g) const {
    const int n = s->robot.n();
    VecN<S> qs(n);
    for (int i = 0; i < n; ++i) qs(i) = q[i];
    RobotData<S> rd;
    ComputeKinematics(s->robot, qs, &rd);
    FeatureData<S> fd;
    ComputeFeatures(s->features, rd, &fd);
    *E = S(0);
    const double W = s->camera.width, H = s->camera.height;
    for (int i = 0; i < p; ++i) {
      S z;
      Vec2<S> xi;
      Project(theta, fd.x[i], &z, &xi);
      const Vec2<S> d = xi - xi_d.segment<2>(2 * i).cast<S>();
      *E += S(0.5) * z * d.dot(s->gains.Kp.cast<S>() * d);
      if (g) {
        g[5 * i + 0] = xi(0) - S(margin);
        g[5 * i + 1] = S(W - margin) - xi(0);
        g[5 * i + 2] = xi(1) - S(margin);
        g[5 * i + 3] = S(H - margin) - xi(1);
        g[5 * i + 4] = z - S(min_depth);
      }
    }
  }
  // Constraint scale: pixels against the image size, depth against 1 m.
  double Scale(int j) const {
    const int side = j % 5;
    return side == 4 ? 1.0 : (side < 2 ? s->camera.width : s->camera.height);
  }
};

class BoundaryNlp final : public Ipopt::TNLP {
 public:
  using Index = Ipopt::Index;
  using Number = Ipopt::Number;
  using Jet = ceres::Jet<double, kMaxJoints>;

  BoundaryNlp(const Evaluator& ev, const VectorNd& start, const VectorNd& lo, const VectorNd& hi, int active)
      : ev_(ev), start_(start), lo_(lo), hi_(hi), active_(active), n_(static_cast<int>(start.size())), m_(1 + ev.p) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = n_;
    m = m_;
    nnz_jac_g = n_ * m_;
    nnz_h_lag = 0;
    style = TNLP::C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l, Number* g_u) override {
    for (int i = 0; i < n_; ++i) {
      x_l[i] = lo_(i);
      x_u[i] = hi_(i);
    }
    // Constraint 0: the active one, = 0; then every depth >= the minimum (upper bound above
    // nlp_upper_bound_inf: none).
    for (int j = 0; j < m_; ++j) {
      g_l[j] = 0.0;
      g_u[j] = j == 0 ? 0.0 : 2e19;
    }
    return true;
  }
  bool get_starting_point(Index, bool init_x, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    if (init_x)
      for (int i = 0; i < n_; ++i) x[i] = start_(i);
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& obj) override {
    double E;
    ev_.Eval(x, &E, static_cast<double*>(nullptr));
    obj = E;
    return std::isfinite(E);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* grad) override {
    Jet q[kMaxJoints], E;
    for (int i = 0; i < n_; ++i) q[i] = Jet(x[i], i);
    ev_.Eval(q, &E, static_cast<Jet*>(nullptr));
    for (int i = 0; i < n_; ++i) grad[i] = E.v[i];
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    double E, all[5 * kMaxPoints];
    ev_.Eval(x, &E, all);
    Select(all, g);
    return true;
  }
  template <class S> void Select(const S* all, S* g) const {
    g[0] = all[active_];
    for (int i = 0; i < ev_.p; ++i) g[1 + i] = all[5 * i + 4];
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* iRow, Index* jCol, Number* values) override {
    if (!values) {
      for (int j = 0, k = 0; j < m_; ++j)
        for (int i = 0; i < n_; ++i, ++k) {
          iRow[k] = j;
          jCol[k] = i;
        }
      return true;
    }
    Jet q[kMaxJoints], E, all[5 * kMaxPoints], g[1 + kMaxPoints];
    for (int i = 0; i < n_; ++i) q[i] = Jet(x[i], i);
    ev_.Eval(q, &E, all);
    Select(all, g);
    for (int j = 0, k = 0; j < m_; ++j)
      for (int i = 0; i < n_; ++i, ++k) values[k] = g[j].v[i];
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Index, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number obj, const Ipopt::IpoptData* ip_data,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    x_.resize(n_);
    for (int i = 0; i < n_; ++i) x_(i) = x[i];
    obj_ = obj;
    iterations_ = ip_data ? ip_data->iter_count() : -1;
  }

  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
  VectorNd x_;
  double obj_ = 0.0;
  int iterations_ = 0;

 private:
  const Evaluator& ev_;
  VectorNd start_, lo_, hi_;
  int active_, n_, m_;
};

const char* kSide[] = {"u = margin", "u = width - margin", "v = margin", "v = height - margin", "depth = min"};

}  // namespace

Certificate CertifyRegion(const VerifyOptions& options, const Scenario& s) {
  Certificate cert;
  const int n = s.robot.n(), p = s.features.p();
  Evaluator ev{&s, s.camera.Theta(), Eigen::VectorXd(), options.margin_px, options.min_depth, p};
  ev.xi_d = ProjectFeatures(s.robot, s.features, ev.theta, s.task.desired_q).xi;
  const VectorNd q0 = s.task.q0;
  const VectorNd lo = q0.array() - M_PI, hi = q0.array() + M_PI;

  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Options()->SetNumericValue("tol", 1e-8);
  app->Options()->SetNumericValue("constr_viol_tol", 1e-9);
  app->Options()->SetIntegerValue("max_iter", 200);
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    cert.reason = "Ipopt failed to initialize";
    return cert;
  }
  // Starts: q0, then a seeded sample of the box q0 +- pi. Each start is pushed towards the
  // constraint nearest to it (relative to the image size / 1 m).
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < options.starts; ++k) {
    // A start in front of the camera (depth constraints satisfied): behind it the image
    // term and the pixel constraints are meaningless and Ipopt wanders.
    VectorNd start = q0;
    double E0;
    std::vector<double> g(5 * p);
    for (int tries = 0; k > 0 && tries < 100; ++tries) {
      start = q0;
      for (int i = 0; i < n; ++i) start(i) += M_PI * u(rng);
      ev.Eval(start.data(), &E0, g.data());
      bool front = true;
      for (int i = 0; i < p; ++i) front = front && g[5 * i + 4] > 0;
      if (front) break;
    }
    ev.Eval(start.data(), &E0, g.data());
    int active = 0;
    for (int j = 1; j < 5 * p; ++j)
      if (g[j] / ev.Scale(j) < g[active] / ev.Scale(active)) active = j;
    Ipopt::SmartPtr<BoundaryNlp> nlp = new BoundaryNlp(ev, start, lo, hi, active);
    const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(nlp));
    ++cert.starts;
    if (st != Ipopt::Solve_Succeeded && st != Ipopt::Solved_To_Acceptable_Level) continue;
    ++cert.converged_starts;
    if (nlp->obj_ < best) {
      best = nlp->obj_;
      cert.boundary_q = nlp->x_;
      cert.boundary_constraint = "point " + std::to_string(active / 5 + 1) + ": " + kSide[active % 5];
      cert.boundary_index = active;
      double E;
      ev.Eval(nlp->x_.data(), &E, g.data());
      cert.boundary_residual = std::abs(g[active]);
    }
  }
  if (cert.converged_starts == 0) {
    cert.reason = "no start converged on the boundary";
    return cert;
  }
  cert.computed = true;
  cert.c_star = best;

  // V_lambda(x0) < lambda c*  <=>  f(lambda) = -A lambda^2 + B lambda - C > 0 with
  // A = K1 |theta|^2 / 2, B = c* - E0 + K1 theta.theta-hat0, C = K1 |theta-hat0|^2 / 2 + KE0.
  const Vector12d th = ev.theta, th0 = s.estimate.Theta();
  const double K1 = s.gains.K1;
  const double E0 = ImageTerm(s, q0);
  const double KE0 = 0.5 * s.task.dq0.dot(EvaluateDynamics(s.robot, q0, s.task.dq0).H * s.task.dq0);
  const double D = cert.c_star - E0, sdot = th.dot(th0), tt = th.squaredNorm(), hh = th0.squaredNorm();
  const double A = 0.5 * K1 * tt, B = D + K1 * sdot;  // C enters through V0 below
  cert.lambda = B > 0 ? B / (2 * A) : 1.0;
  cert.c_lambda = cert.lambda * cert.c_star;
  cert.V0 = KE0 + cert.lambda * E0 + 0.5 * K1 * (cert.lambda * th - th0).squaredNorm();
  cert.certified = B > 0 && cert.V0 < cert.c_lambda;
  // What would certify: the largest K1 (g(K1) = (D + K1 s)^2 - K1 tt (K1 hh + 2 KE0) > 0 with
  // D + K1 s > 0), and the largest angle between theta-hat0 and theta at |theta-hat0| fixed.
  if (D > 0) {
    const double a = tt * hh - sdot * sdot, b = 2 * D * sdot - 2 * tt * KE0;
    if (a <= 1e-12 * tt * hh) {
      if (b >= 0) cert.K1_max.reset();  // unbounded
      else cert.K1_max = D * D / -b;
    } else {
      cert.K1_max = (b + std::sqrt(b * b + 4 * a * D * D)) / (2 * a);
    }
    const double rhs = (std::sqrt(tt) * std::sqrt(hh + 2 * KE0 / K1) - D / K1) / std::sqrt(tt * hh);
    if (rhs <= -1) cert.angle_max_deg = 180.0;
    else if (rhs < 1) cert.angle_max_deg = std::acos(rhs) * 180 / M_PI;
  }
  cert.reason = cert.certified ? "V_lambda(x0) < lambda c*: no trajectory from x0 reaches the boundary"
                               : (D <= 0 ? "the image term at q0 already exceeds c*"
                                         : "V_lambda(x0) >= lambda c* for every lambda > 0");
  return cert;
}

}  // namespace uvs
