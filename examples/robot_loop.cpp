// Run the law on your robot: a 1 kHz joint loop with a 30 Hz camera, written the way it runs on
// hardware, against the simulator's plant (uvs::PlantSimulator) standing in for the robot and
// the camera. The controller never reads the true camera or the plant: only joint angles,
// pixels and its own model. Checks its own result (Drake-style): exit 0 when the image error
// fell inside the scenario's 1 px band within the run, 1 otherwise.
#include <cstdio>

#include "core/controller.hpp"
#include "io/scenario_io.hpp"
#include "sim/plant.hpp"

int main() {
  // thesis-sim2's robot, camera, points and gains; the joint loop reads encoders at 1 kHz.
  const uvs::Scenario s = uvs::LoadScenarioPreset("thesis-sim2");
  const double Tj = 0.001, duration = 80.0;
  const int ticks_per_image = 33;  // a 30.3 Hz camera
  uvs::ControllerModel model = uvs::MakeControllerModel(s);
  model.joint_period = Tj;
  uvs::AdaptiveController ctrl(model);
  uvs::PlantSimulator robot(s.robot, s.features, s.camera.Theta(), s.task.q0, s.task.dq0);

  uvs::VectorNd tau(s.robot.n());
  double error_px = 0.0;
  const long ticks = static_cast<long>(duration / Tj);
  for (long k = 0; k < ticks; ++k) {
    const double t = k * Tj;
    if (k % ticks_per_image == 0) {                      // a camera frame: pixels + the q it shows
      const uvs::Image frame = robot.Camera();
      ctrl.OnImage(t, robot.q(), frame.xi);
      error_px = uvs::MaxPointError(frame.xi - model.xi_d);
    }
    if (ctrl.TorqueFromEncoders(t, robot.q(), &tau) != uvs::ControllerStatus::kOk) return 1;
    if (robot.Step(tau, Tj) != uvs::PlantStatus::kOk) {  // the drives apply tau for Tj
      std::fprintf(stderr, "robot_loop: %s\n", robot.message().c_str());
      return 1;
    }
    ctrl.Advance(Tj);                                   // theta-hat over the tick
    if (k % 10000 == 0) std::printf("t = %5.1f s  error %8.3f px\n", t, error_px);
  }
  const bool ok = error_px < s.sim.converged_px;  // the scenario's band, 1 px
  std::printf("robot_loop: %s, image error %.3f px after %.0f s (1 kHz joint loop, 30 Hz camera)\n",
              ok ? "converged" : "NOT converged", error_px, duration);
  return ok ? 0 : 1;
}
