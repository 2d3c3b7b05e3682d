// Feature points on the tool and their images (spec §3, §4, §5).
#pragma once

#include <array>
#include <vector>

#include "core/camera.hpp"
#include "core/robot.hpp"

namespace uvs {

constexpr int kMaxPoints = 16;  ///< capacity for p, the number of feature points

/// p >= 3 points rigidly attached to the tool, offsets in the tool frame E (m).
struct Features {
  std::vector<Vector3d> points;
  int p() const { return static_cast<int>(points.size()); }
};

/// Workspace: positions x_i (base frame, m) and Jacobians J_i = dx_i/dq (3 x n, m/rad).
template <class S> struct FeatureData {
  int p = 0;
  std::array<Vec3<S>, kMaxPoints> x;
  std::array<Mat3N<S>, kMaxPoints> J;
};

/// x_i = p_E + R_E r_i and J_i = J_v - [R_E r_i]x J_w of the tool (spec §3): since every
/// point moves with the last link, J_i's columns are z_j x (x_i - o_j).
/// Needs ComputeKinematics first.
template <class S>
void ComputeFeatures(const Features& features, const RobotData<S>& robot, FeatureData<S>* out) {
  out->p = features.p();
  for (int i = 0; i < out->p; ++i) {
    out->x[i] = robot.p_E + robot.R_E * features.points[i].template cast<S>();
    out->J[i] = PointJacobian(robot, out->x[i]);
  }
}

/// "Kinematics, then features": frames of `model` at q, then every point's x_i and J_i.
template <class S>
void PositionFeatures(const RobotModel& model, const Features& features, const VecN<S>& q,
                      RobotData<S>* robot, FeatureData<S>* out) {
  ComputeKinematics(model, q, robot);
  ComputeFeatures(features, *robot, out);
}

/// The image of every point under theta: depths z (p) and pixels xi (2p, u1 v1 u2 v2 ...).
struct Image {
  Eigen::VectorXd z;
  Eigen::VectorXd xi;
};
Image ProjectFeatures(const RobotModel& model, const Features& features, const Vector12d& theta,
                      const VectorNd& q);
/// The same for points already positioned (ComputeFeatures done).
Image ImageOf(const FeatureData<double>& fd, const Vector12d& theta);

/// max over points of |dxi_i| (px), dxi = xi - xi_d (2p): the error the band is checked on.
double MaxPointError(const Eigen::VectorXd& dxi);

/// Result of SolveDesiredPose.
struct PoseFit {
  VectorNd q;
  double residual_px = 0.0;  ///< max over points of |xi_i(q) - target_i| (px)
  int iterations = 0;
};

/// The joint vector whose image under theta is nearest (least squares, Levenberg-Marquardt
/// from q_start) to `target_px` (2p, u1 v1 ...). Used to turn desired_pixels into desired_q.
PoseFit SolveDesiredPose(const RobotModel& model, const Features& features,
                         const Vector12d& theta, const Eigen::VectorXd& target_px,
                         const VectorNd& q_start);

}  // namespace uvs
