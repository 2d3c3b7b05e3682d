// Uses an installed uvs through its public headers only: load a built-in scenario, simulate
// a few seconds, and check that the image error fell. Exit 0 on success, 1 otherwise.
#include <cstdio>

#include <uvs/io/scenario_io.hpp>
#include <uvs/core/controller.hpp>
#include <uvs/sim/simulate.hpp>
#include <uvs/uvs.hpp>  // every public header: each must compile from the installed tree

int main() {
  uvs::Scenario scenario = uvs::LoadScenarioPreset("thesis-sim2", {"sim.duration=5"});
  uvs::SimulationOptions options;
  options.record_trajectory = false;
  uvs::SimulationResult result;
  uvs::Simulate(options, scenario, &result);
  const uvs::SimulationSummary& s = result.summary;
  std::printf("%s\n", s.BriefReport().c_str());
  // thesis-sim2 starts ~100 px from its target; after 5 s the error must have fallen well
  // below where it started (the continuous run is under 20 px by then).
  const bool fell = s.max_error_px > 0.0 && s.final_error_px < 0.5 * s.max_error_px;
  std::printf("consumer: %s (final %.3f px, largest %.3f px)\n", fell ? "ok" : "FAILED",
              s.final_error_px, s.max_error_px);
  // The controller from the installed headers: one frame, one torque, one tick of theta-hat.
  uvs::AdaptiveController ctrl(uvs::MakeControllerModel(scenario));
  const uvs::Image frame =
      uvs::ProjectFeatures(scenario.robot, scenario.features, scenario.camera.Theta(), scenario.task.q0);
  uvs::VectorNd tau(scenario.robot.n());
  const bool stepped = ctrl.OnImage(0.0, scenario.task.q0, frame.xi) == uvs::ControllerStatus::kOk &&
                       ctrl.Torque(0.0, scenario.task.q0, scenario.task.dq0, &tau) == uvs::ControllerStatus::kOk &&
                       ctrl.Advance(1e-3) == uvs::ControllerStatus::kOk && tau.allFinite();
  std::printf("consumer: controller %s (tau = %.4f %.4f %.4f N m)\n", stepped ? "ok" : "FAILED", tau(0), tau(1), tau(2));
  return fell && stepped ? 0 : 1;
}
