// Fixed-capacity Eigen types shared by every module.
//
// The joint count n is a run-time value (3 for the thesis's arm, 6 for the full PUMA),
// but never larger than kMaxJoints. Matrices whose size depends on n use Eigen's
// "dynamic size, fixed capacity" form, so nothing in a right-hand-side evaluation
// touches the heap, and the same code runs on double and on AD scalars (ceres::Jet).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace uvs {

constexpr int kMaxJoints = 7;   ///< capacity for n (a 7-joint redundant arm fits)
constexpr int kThetaSize = 12;  ///< m = 12: the 3x4 projection matrix, row-major (spec §4)

template <class S> using Vec2 = Eigen::Matrix<S, 2, 1>;
template <class S> using Vec3 = Eigen::Matrix<S, 3, 1>;
template <class S> using Vec4 = Eigen::Matrix<S, 4, 1>;
template <class S> using Mat2 = Eigen::Matrix<S, 2, 2>;
template <class S> using Mat3 = Eigen::Matrix<S, 3, 3>;
template <class S> using Mat34 = Eigen::Matrix<S, 3, 4>;
template <class S> using Vec12 = Eigen::Matrix<S, kThetaSize, 1>;
template <class S> using Mat12 = Eigen::Matrix<S, kThetaSize, kThetaSize>;

/// n-vector (joint space), capacity kMaxJoints.
template <class S> using VecN = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
/// n x n matrix (joint space), capacity kMaxJoints^2.
template <class S>
using MatN = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
/// 3 x n Jacobian.
template <class S> using Mat3N = Eigen::Matrix<S, 3, Eigen::Dynamic, 0, 3, kMaxJoints>;
/// 2 x n image Jacobian.
template <class S> using Mat2N = Eigen::Matrix<S, 2, Eigen::Dynamic, 0, 2, kMaxJoints>;
/// n x 12 regressor W.
template <class S>
using MatN12 = Eigen::Matrix<S, Eigen::Dynamic, kThetaSize, 0, kMaxJoints, kThetaSize>;
/// 2 x 12 projection regressor Y_j.
template <class S> using Mat2x12 = Eigen::Matrix<S, 2, kThetaSize>;
/// 3 x 12 block B_i of W.
template <class S> using Mat3x12 = Eigen::Matrix<S, 3, kThetaSize>;

using Vector2d = Vec2<double>;
using Vector3d = Vec3<double>;
using Matrix3d = Mat3<double>;
using Matrix34d = Mat34<double>;
using Vector12d = Vec12<double>;
using Matrix12d = Mat12<double>;
using VectorNd = VecN<double>;
using MatrixNd = MatN<double>;

/// Skew-symmetric matrix [v]x with [v]x w = v x w.
template <class S> Mat3<S> skew(const Vec3<S>& v) {
  Mat3<S> m;
  m << S(0), -v(2), v(1), v(2), S(0), -v(0), -v(1), v(0), S(0);
  return m;
}

}  // namespace uvs
