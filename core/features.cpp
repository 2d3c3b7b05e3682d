#include "core/features.hpp"

#include <Eigen/Dense>

namespace uvs {

Image ProjectFeatures(const RobotModel& model, const Features& features, const Vector12d& theta,
                      const VectorNd& q) {
  RobotData<double> rd;
  ComputeKinematics(model, q, &rd);
  FeatureData<double> fd;
  ComputeFeatures(features, rd, &fd);
  return ImageOf(fd, theta);
}

Image ImageOf(const FeatureData<double>& fd, const Vector12d& theta) {
  Image im;
  im.z.resize(fd.p);
  im.xi.resize(2 * fd.p);
  for (int i = 0; i < fd.p; ++i) {
    Vector2d xi;
    Project(theta, fd.x[i], &im.z(i), &xi);
    im.xi.segment<2>(2 * i) = xi;
  }
  return im;
}

double MaxPointError(const Eigen::VectorXd& dxi) {
  double e = 0.0;
  for (int i = 0; i + 1 < dxi.size(); i += 2) e = std::max(e, dxi.segment<2>(i).norm());
  return e;
}

PoseFit SolveDesiredPose(const RobotModel& model, const Features& features,
                         const Vector12d& theta, const Eigen::VectorXd& target_px,
                         const VectorNd& q_start) {
  const int n = model.n(), p = features.p();
  PoseFit fit;
  fit.q = q_start;
  auto residual = [&](const VectorNd& q, Eigen::VectorXd* r, Eigen::MatrixXd* Jr) {
    RobotData<double> rd;
    ComputeKinematics(model, q, &rd);
    FeatureData<double> fd;
    ComputeFeatures(features, rd, &fd);
    r->resize(2 * p);
    if (Jr) Jr->resize(2 * p, n);
    for (int i = 0; i < p; ++i) {
      double z;
      Vector2d xi;
      Project(theta, fd.x[i], &z, &xi);
      r->segment<2>(2 * i) = xi - target_px.segment<2>(2 * i);
      // xi-dot = D_i q-dot / z_i (spec §5).
      if (Jr) {
        Eigen::Matrix<double, 2, 3> A;
        for (int c = 0; c < 3; ++c) {
          A(0, c) = theta(c) - xi(0) * theta(8 + c);
          A(1, c) = theta(4 + c) - xi(1) * theta(8 + c);
        }
        Jr->block(2 * i, 0, 2, n) = (A * fd.J[i]) / z;
      }
    }
  };
  Eigen::VectorXd r, r_new;
  Eigen::MatrixXd Jr;
  residual(fit.q, &r, &Jr);
  double mu = 1e-3;
  bool converged = false;
  for (fit.iterations = 0; fit.iterations < 200 && !converged; ++fit.iterations) {
    const Eigen::MatrixXd JtJ = Jr.transpose() * Jr;
    const Eigen::VectorXd g = Jr.transpose() * r;
    if (g.norm() < 1e-12 * (1.0 + r.norm())) break;
    bool improved = false;
    for (int tries = 0; tries < 30 && !improved; ++tries) {
      Eigen::MatrixXd A = JtJ;
      A.diagonal().array() += mu * (1.0 + JtJ.diagonal().array());
      const VectorNd step = -A.ldlt().solve(g);
      const VectorNd q_new = fit.q + step;
      residual(q_new, &r_new, nullptr);
      if (r_new.allFinite() && r_new.squaredNorm() < r.squaredNorm()) {
        fit.q = q_new;
        improved = true;
        mu = std::max(mu / 3.0, 1e-12);
        converged = step.norm() < 1e-14 * (1.0 + fit.q.norm());
      } else {
        mu *= 4.0;
      }
    }
    if (!improved) break;
    residual(fit.q, &r, &Jr);
  }
  residual(fit.q, &r, nullptr);
  fit.residual_px = MaxPointError(r);
  return fit;
}

}  // namespace uvs
