// The sampled mode against its continuous version (issue 15, README "Integrators"): each case
// with both integrators, trajectories recorded (a sampled run's camera instants are rows).
// Counters: steps, rhs, jac, rhs_per_interval (over the clock intervals of the run), wall_time_ms (the
// integration as summary.json's wall_time_s measures it).
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "io/scenario_io.hpp"
#include "sim/simulate.hpp"

namespace {

struct Case {
  const char* preset;
  std::vector<std::string> set;
};

// thesis-experiment as shipped (camera 120 ms, joint loop 2 ms, encoder differences), its
// continuous version, the camera alone (joint loop continuous), thesis-sim2 with a 2 ms camera
// and the joint loop continuous, continuous, and a stiff one: K2 x 100 on that (theta-hat's
// fastest rate about 2e5 1/s, 400 times the camera rate); then single-rate 2 ms as spec §11
// defines it (T_j = T_s: the torque held), the same with K2 x 100, and the calibrating preset
// (information Gamma, rates spread over 13 decades) single-rate at 2 ms.
const Case kCases[] = {
    {"thesis-experiment", {}},
    {"thesis-experiment", {"sim.mode=continuous", "sim.velocity=exact", "noise.quantize=false"}},
    {"thesis-experiment", {"sim.joint_period=0", "sim.velocity=exact"}},
    {"thesis-sim2", {"sim.duration=20", "sim.mode=sampled", "sim.sample_period=0.002"}},
    {"thesis-sim2", {"sim.duration=20"}},
    {"thesis-sim2", {"sim.duration=5", "sim.mode=sampled", "sim.sample_period=0.002", "gains.K2=0.04"}},
    {"thesis-sim2", {"sim.duration=20", "sim.mode=sampled", "sim.sample_period=0.002", "sim.joint_period=0.002"}},
    {"thesis-sim2", {"sim.duration=5", "sim.mode=sampled", "sim.sample_period=0.002", "sim.joint_period=0.002",
                     "gains.K2=0.04"}},
    {"calibrating", {"sim.mode=sampled", "sim.sample_period=0.002", "sim.joint_period=0.002"}},
};

std::string Label(const Case& c) {
  std::string s = c.preset;
  for (const std::string& kv : c.set)
    if (kv.rfind("sim.duration", 0) != 0 && kv.rfind("sim.mode", 0) != 0) s += " " + kv.substr(kv.find('.') + 1);
  return s;
}

void BM_Run(benchmark::State& state) {
  const Case& c = kCases[state.range(0)];
  const uvs::Scenario s = uvs::LoadScenarioPreset(c.preset, c.set);
  uvs::SimulationOptions options;
  const uvs::Integrator which[] = {uvs::Integrator::kBdf, uvs::Integrator::kAuto, uvs::Integrator::kRk};
  options.integrator = which[state.range(1)];
  options.step_budget = -1;
  uvs::SimulationResult r;
  double wall = 0;
  for (auto _ : state) {
    uvs::Simulate(options, s, &r);
    wall += r.summary.wall_time_s;
  }
  const uvs::SimSpec& m = s.sim;
  double period = m.duration;
  if (m.mode == uvs::SimMode::kSampled) period = m.joint_period > 0 ? std::min(m.sample_period, m.joint_period) : m.sample_period;
  const double intervals = m.duration / period;
  state.SetLabel(Label(c) + " [" + r.summary.solver.integrator + "]");
  state.counters["steps"] = static_cast<double>(r.summary.solver.steps);
  state.counters["rhs"] = static_cast<double>(r.summary.solver.rhs_evals);
  state.counters["jac"] = static_cast<double>(r.summary.solver.jac_evals);
  state.counters["rhs_per_interval"] = static_cast<double>(r.summary.solver.rhs_evals) / intervals;
  state.counters["wall_time_ms"] = 1e3 * wall / static_cast<double>(state.iterations());
}
// Each sampled case with bdf (0) and auto (1), the torque-held ones with rk (2) too (the whole
// state in explicit steps); the continuous ones with auto (bdf there).
BENCHMARK(BM_Run)->Args({0, 0})->Args({0, 1})->Args({0, 2})->Args({1, 0})->Args({2, 0})->Args({2, 1})
    ->Args({3, 0})->Args({3, 1})->Args({4, 0})->Args({5, 0})->Args({5, 1})->Args({6, 0})->Args({6, 1})
    ->Args({6, 2})->Args({7, 0})->Args({7, 1})->Args({8, 0})->Args({8, 1})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
