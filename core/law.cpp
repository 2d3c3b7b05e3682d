#include "core/law.hpp"

namespace uvs {

double ImageEnergy(const Eigen::VectorXd& z, const Eigen::VectorXd& dxi,
                   const Eigen::Matrix2d& Kp) {
  double e = 0.0;
  for (int i = 0; i < z.size(); ++i) {
    const Vector2d d = dxi.segment<2>(2 * i);
    e += 0.5 * z(i) * d.dot(Kp * d);
  }
  return e;
}

double LyapunovFunction(const MatrixNd& H, const VectorNd& dq, const Eigen::VectorXd& z,
                        const Eigen::VectorXd& dxi, const Eigen::Matrix2d& Kp, double K1,
                        const Vector12d& theta, const Vector12d& theta_hat, double lambda) {
  return 0.5 * dq.dot(H * dq) + lambda * ImageEnergy(z, dxi, Kp) +
         0.5 * K1 * (lambda * theta - theta_hat).squaredNorm();
}

double LyapunovRateExpected(const MatrixNd& Kv, const VectorNd& dq, double K1, double K2,
                            const Matrix12d& YtY, const Vector12d& theta_hat) {
  return -dq.dot(Kv * dq) - K1 * K2 * theta_hat.dot(YtY * theta_hat);
}

}  // namespace uvs
