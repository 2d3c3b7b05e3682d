// A snapshot of the model at one configuration: what `uvs model` prints.
#pragma once

#include "core/scenario.hpp"

namespace uvs {

struct ModelSnapshot {
  std::string scenario, robot;
  VectorNd q, dq;
  MatrixNd H;             ///< kg m^2
  VectorNd G, Cdq;        ///< N m
  Matrix3d tool_R;        ///< tool orientation (base frame)
  Vector3d tool_p;        ///< m
  std::vector<Vector3d> points;  ///< feature points, base frame (m)
  Eigen::VectorXd z;      ///< depths under the true camera (m)
  Eigen::VectorXd xi;     ///< pixels under the true camera (2p)
  Eigen::VectorXd xi_d;   ///< desired pixels (2p): the image at desired_q
  VectorNd desired_q;
};

/// Evaluates the scenario's robot and true camera at (q, dq). Needs a camera and a task.
ModelSnapshot Inspect(const Scenario& s, const VectorNd& q, const VectorNd& dq);

}  // namespace uvs
