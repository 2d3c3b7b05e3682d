#include "identify/interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace uvs {

const char* ToString(Interpolation kind) { return kind == Interpolation::kLinear ? "linear" : "cubic"; }

StreamInterpolator::StreamInterpolator(std::vector<double> t, std::vector<Eigen::VectorXd> y, Interpolation kind)
    : t_(std::move(t)), y_(std::move(y)), kind_(kind) {
  const int N = size();
  if (N < 2 || static_cast<int>(y_.size()) != N) throw std::invalid_argument("StreamInterpolator: needs 2 samples or more");
  for (int k = 0; k + 1 < N; ++k)
    if (!(t_[k + 1] > t_[k])) throw std::invalid_argument("StreamInterpolator: t must increase strictly");
  if (kind_ != Interpolation::kCubic) return;
  m_.resize(N);
  auto d = [&](int k) -> Eigen::VectorXd { return (y_[k + 1] - y_[k]) / Length(k); };
  if (N == 2) {
    m_[0] = m_[1] = d(0);
    return;
  }
  for (int k = 1; k + 1 < N; ++k) {
    const double hm = Length(k - 1), hp = Length(k);
    m_[k] = (hm * d(k) + hp * d(k - 1)) / (hm + hp);
  }
  // Ends: the parabola through the first (last) three samples.
  const Eigen::VectorXd c0 = (d(1) - d(0)) / (t_[2] - t_[0]);
  m_[0] = d(0) - c0 * Length(0);
  const Eigen::VectorXd c1 = (d(N - 2) - d(N - 3)) / (t_[N - 1] - t_[N - 3]);
  m_[N - 1] = d(N - 2) + c1 * Length(N - 2);
}

int StreamInterpolator::Interval(double s) const {
  if (!(s >= t_.front() && s <= t_.back())) return -1;
  const auto it = std::upper_bound(t_.begin(), t_.end(), s);
  const int k = static_cast<int>(it - t_.begin()) - 1;
  return std::min(k, size() - 2);
}

double StreamInterpolator::LongestInterval(double s0, double s1) const {
  const int k0 = Interval(s0), k1 = Interval(s1);
  double longest = 0.0;
  for (int k = std::max(0, k0); k <= k1; ++k) longest = std::max(longest, Length(k));
  return longest;
}

double StreamInterpolator::MedianPeriod() const {
  std::vector<double> h(t_.size() - 1);
  for (std::size_t k = 0; k < h.size(); ++k) h[k] = t_[k + 1] - t_[k];
  std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
  return h[h.size() / 2];
}

void StreamInterpolator::Evaluate(int k, double s, Eigen::VectorXd* y, Eigen::VectorXd* dy) const {
  const double h = Length(k), a = (s - t_[k]) / h;
  if (kind_ == Interpolation::kLinear) {
    const Eigen::VectorXd d = (y_[k + 1] - y_[k]) / h;
    *y = y_[k] + (s - t_[k]) * d;
    if (dy) *dy = d;
    return;
  }
  // Cubic Hermite basis on a in [0, 1].
  const double a2 = a * a, a3 = a2 * a;
  const double h00 = 2 * a3 - 3 * a2 + 1, h10 = a3 - 2 * a2 + a, h01 = -2 * a3 + 3 * a2, h11 = a3 - a2;
  *y = h00 * y_[k] + h10 * h * m_[k] + h01 * y_[k + 1] + h11 * h * m_[k + 1];
  if (dy) {
    const double d00 = 6 * a2 - 6 * a, d10 = 3 * a2 - 4 * a + 1, d01 = -6 * a2 + 6 * a, d11 = 3 * a2 - 2 * a;
    *dy = (d00 * y_[k] + d01 * y_[k + 1]) / h + d10 * m_[k] + d11 * m_[k + 1];
  }
}

OrientationInterpolator::OrientationInterpolator(std::vector<double> t, std::vector<Eigen::Quaterniond> q)
    : t_(std::move(t)), q_(std::move(q)) {
  for (Eigen::Quaterniond& e : q_) e.normalize();  // the reader checked |q| = 1 to 1e-6
  for (std::size_t k = 1; k < q_.size(); ++k)
    if (q_[k].coeffs().dot(q_[k - 1].coeffs()) < 0.0) q_[k].coeffs() = -q_[k].coeffs();
  phi_.resize(q_.empty() ? 0 : q_.size() - 1);
  for (std::size_t k = 0; k + 1 < q_.size(); ++k) {
    const Eigen::AngleAxisd d(q_[k + 1] * q_[k].conjugate());
    phi_[k] = d.angle() * d.axis();
  }
}

void OrientationInterpolator::Evaluate(int k, double s, Eigen::Matrix3d* R, Eigen::Vector3d* w) const {
  const double h = t_[k + 1] - t_[k], a = (s - t_[k]) / h;
  // Slerp as the base-frame rotation a phi_k applied to R_k (the same curve as Eigen's slerp).
  const double angle = a * phi_[k].norm();
  const Eigen::Matrix3d Ra = angle > 0.0 ? Eigen::AngleAxisd(angle, phi_[k].normalized()).toRotationMatrix()
                                         : Eigen::Matrix3d::Identity();
  *R = Ra * q_[k].toRotationMatrix();
  if (w) *w = phi_[k] / h;
}

}  // namespace uvs
