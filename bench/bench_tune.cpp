// The tuning goal of issue 6: thesis-sim2 over an 80 s horizon, the thesis-gains run's per-joint
// peak |tau_j| as the torque limit. Counters: the start's and the tuned convergence times and
// their ratio (goal: >= 3), evaluations; the time is the whole tuning run (goal: < 60 s, 2 cores).
#include <benchmark/benchmark.h>

#include "io/scenario_io.hpp"
#include "sim/simulate.hpp"
#include "tune/tune.hpp"

namespace {

void BM_TuneThesisSim2(benchmark::State& state) {
  const uvs::Scenario s = uvs::LoadScenarioPreset("thesis-sim2");
  uvs::SimulationResult thesis;
  uvs::Simulate(uvs::SimulationOptions{}, s, &thesis);
  uvs::TuneOptions o;
  o.horizon = 80;
  o.max_evals = static_cast<int>(state.range(0));
  const uvs::VectorNd peak = thesis.summary.max_abs_tau;
  o.torque_limit.assign(peak.data(), peak.data() + peak.size());
  uvs::TuneResult r;
  for (auto _ : state) uvs::Tune(o, {s}, &r);
  state.counters["start_s"] = r.summary.start_objective;
  state.counters["tuned_s"] = r.summary.best_objective;
  state.counters["speedup"] = r.summary.start_objective / r.summary.best_objective;
  state.counters["evaluations"] = r.summary.evaluations;
}
BENCHMARK(BM_TuneThesisSim2)->Arg(300)->Arg(1000)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
