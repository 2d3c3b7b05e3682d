// The simulator's plant alone: the robot's dynamics under a torque the user's controller holds
// over each joint period, and the true camera's image. What a user's own loop (examples/
// robot_loop.cpp, or a test of a controller) steps in place of a real robot; the simulator's
// closed loop integrates these same equations together with theta-hat.
#pragma once

#include <memory>
#include <string>

#include "core/features.hpp"

namespace uvs {

struct PlantOptions {
  double rtol = 1e-10;     ///< CVODES relative tolerance
  double atol = 1e-12;     ///< absolute tolerance (rad, rad/s)
  long max_steps = 100000; ///< per Step
  bool IsValid(std::string* why) const;
};

enum class PlantStatus { kOk, kFailed };

class PlantSimulator {
 public:
  /// robot, features: the true robot and points; theta: the true camera (spec §4).
  /// Throws std::invalid_argument for sizes that do not match or invalid options.
  PlantSimulator(const RobotModel& robot, const Features& features, const Vector12d& theta,
                 const VectorNd& q0, const VectorNd& dq0, const PlantOptions& options = {});
  ~PlantSimulator();
  PlantSimulator(const PlantSimulator&) = delete;
  PlantSimulator& operator=(const PlantSimulator&) = delete;

  /// H(q) q-ddot = tau - C(q, q-dot) q-dot - G(q) (spec §2) over [t, t + dt] with tau (n, N m)
  /// held (zero-order hold), by CVODES (BDF, Newton, dense). kFailed keeps the message; the
  /// state is then that of the failure.
  PlantStatus Step(const VectorNd& tau, double dt);

  double t() const;
  const VectorNd& q() const;
  const VectorNd& dq() const;
  /// Every point's pixel under the true camera at q (2p, u1 v1 ...), and their depths (p, m).
  Image Camera() const;
  const std::string& message() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace uvs
