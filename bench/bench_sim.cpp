// Speed of the closed loop: one right-hand side, one exact Jacobian (AD), and a whole
// thesis-sim2 continuous run over 20 s (the README's numbers come from here).
#include <memory>

#include <benchmark/benchmark.h>
#include <ceres/jet.h>

#include "io/scenario_io.hpp"
#include "sim/simulate.hpp"

namespace {

struct Loop {
  uvs::Scenario s = uvs::LoadScenarioPreset("thesis-sim2", {"sim.duration=20"});
  uvs::Plant plant;
  uvs::Controller ctrl;
  uvs::HeldTerms held;
  Eigen::VectorXd x;
  Loop() {
    plant.robot = &s.robot;
    plant.features = &s.features;
    plant.theta = s.camera.Theta();
    ctrl.robot = &s.robot;
    ctrl.features = &s.features;
    ctrl.xi_d = uvs::ProjectFeatures(s.robot, s.features, plant.theta, s.task.desired_q).xi;
    ctrl.gains = s.gains;
    x.resize(2 * s.robot.n() + 12);
    x << s.task.q0, Eigen::Vector3d(0.1, -0.2, 0.3), s.estimate.Theta();
  }
};

void BM_RightHandSide(benchmark::State& state) {
  Loop loop;
  uvs::LoopWorkspace<double> ws;
  Eigen::VectorXd f(loop.x.size());
  for (auto _ : state) {
    uvs::ClosedLoopRhs(loop.plant, loop.ctrl, loop.held, loop.x.data(), f.data(), &ws);
    benchmark::DoNotOptimize(f.data());
  }
}
BENCHMARK(BM_RightHandSide);

void BM_JacobianAutoDiff(benchmark::State& state) {
  using Jet = ceres::Jet<double, 18>;
  Loop loop;
  auto ws = std::make_unique<uvs::LoopWorkspace<Jet>>();
  Jet xj[18], fj[18];
  for (auto _ : state) {
    for (int i = 0; i < 18; ++i) xj[i] = Jet(loop.x(i), i);
    uvs::ClosedLoopRhs(loop.plant, loop.ctrl, loop.held, xj, fj, ws.get());
    benchmark::DoNotOptimize(fj);
  }
}
BENCHMARK(BM_JacobianAutoDiff);

void RunSim2(benchmark::State& state, bool record) {
  const uvs::Scenario s = uvs::LoadScenarioPreset("thesis-sim2", {"sim.duration=20"});
  uvs::SimulationOptions options;
  options.record_trajectory = record;
  uvs::SimulationResult r;
  double wall = 0;
  for (auto _ : state) {
    uvs::Simulate(options, s, &r);
    wall += r.summary.wall_time_s;
  }
  state.counters["steps"] = static_cast<double>(r.summary.solver.steps);
  state.counters["rhs"] = static_cast<double>(r.summary.solver.rhs_evals);
  state.counters["jac"] = static_cast<double>(r.summary.solver.jac_evals);
  state.counters["wall_time_ms"] = 1e3 * wall / static_cast<double>(state.iterations());
}

void BM_ThesisSim2_20s(benchmark::State& state) { RunSim2(state, false); }
BENCHMARK(BM_ThesisSim2_20s)->Unit(benchmark::kMillisecond);

void BM_ThesisSim2_20s_WithTrajectory(benchmark::State& state) { RunSim2(state, true); }
BENCHMARK(BM_ThesisSim2_20s_WithTrajectory)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
