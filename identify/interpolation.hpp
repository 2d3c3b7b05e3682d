// Reading a sampled stream between its samples (issue 18: each image is paired with the joint
// angles, or the tool pose, at its stamp minus the latency, which falls between two joint
// samples). Pure numerics, no files.
//   linear: y(s) = y_k + (s - t_k) d_k, d_k = (y_{k+1} - y_k) / h_k; error O(h^2 y'').
//   cubic:  Hermite on each interval with the slope of the parabola through three neighbouring
//           samples at every knot, m_k = (h_{k-1} d_k + h_k d_{k-1}) / (h_{k-1} + h_k) (one-sided
//           parabolas at the ends); C1, exact for quadratics, error O(h^3 y''') on any grid.
// Orientations (unit quaternions) are read by slerp: a constant angular velocity per interval.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace uvs {

enum class Interpolation { kLinear, kCubic };
const char* ToString(Interpolation kind);

/// y(t) of a vector signal sampled at strictly increasing t (at least 2 samples).
class StreamInterpolator {
 public:
  StreamInterpolator() = default;
  StreamInterpolator(std::vector<double> t, std::vector<Eigen::VectorXd> y, Interpolation kind);

  /// The interval k with t_k <= s <= t_{k+1}; -1 when s is outside [t_0, t_last].
  int Interval(double s) const;
  double Length(int k) const { return t_[k + 1] - t_[k]; }
  /// The longest interval met between s0 <= s1 (both inside the span), s.
  double LongestInterval(double s0, double s1) const;
  double MedianPeriod() const;  ///< s
  double Start() const { return t_.front(); }
  double End() const { return t_.back(); }
  int size() const { return static_cast<int>(t_.size()); }
  Interpolation kind() const { return kind_; }

  /// y(s) and dy/ds (dy may be null) for s on interval k = Interval(s) (k >= 0).
  void Evaluate(int k, double s, Eigen::VectorXd* y, Eigen::VectorXd* dy) const;

 private:
  std::vector<double> t_;
  std::vector<Eigen::VectorXd> y_, m_;  // samples and knot slopes (cubic)
  Interpolation kind_ = Interpolation::kCubic;
};

/// R(s) by slerp between unit quaternions (signs made continuous: q and -q are one rotation,
/// and slerp between q_k and -q_{k+1} would take the long way round), with the angular
/// velocity w (base frame, rad/s): dR/ds = [w]x R.
class OrientationInterpolator {
 public:
  OrientationInterpolator() = default;
  OrientationInterpolator(std::vector<double> t, std::vector<Eigen::Quaterniond> q);
  void Evaluate(int k, double s, Eigen::Matrix3d* R, Eigen::Vector3d* w) const;

 private:
  std::vector<double> t_;
  std::vector<Eigen::Quaterniond> q_;
  std::vector<Eigen::Vector3d> phi_;  // base-frame rotation vector from q_k to q_{k+1}
};

}  // namespace uvs
