// The tuning goal of issue 6: thesis-sim2 over an 80 s horizon, the thesis-gains run's per-joint
// peak |tau_j| (gravity included) as the torque limit; goal: tuned >= 3x faster to the 1 px band,
// the whole tuning run < 60 s on 2 cores.
//
// Which peak: over 80 s the thesis-gains run has not settled (0.87 px, joint 3 still moving) and
// its joint-3 peak, 2.590 N m, is below the 2.695 N m that holds the target, so under it every
// run that settles within the horizon is infeasible. The goal's limit is therefore the peak over
// the run's whole motion, which ends holding the target: max(peak over 80 s, |G(desired_q)|)
// (the same run over 1000 s peaks at that value to 1e-5). Arguments: evaluations, per-joint Kv
// (0/1), limit (1: that peak, 0: the 80 s peak, for the record).
// Counters: the start's and the tuned convergence times, their ratio, evaluations, local runs,
// warnings; the benchmark's time is the whole tuning run.
#include <benchmark/benchmark.h>

#include "core/robot.hpp"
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
  o.per_joint_kv = state.range(1) != 0;
  uvs::VectorNd peak = thesis.summary.max_abs_tau;
  if (state.range(2) != 0)
    peak = peak.cwiseMax(uvs::EvaluateDynamics(s.robot, s.task.desired_q, uvs::VectorNd::Zero(s.robot.n())).G.cwiseAbs());
  o.torque_limit.assign(peak.data(), peak.data() + peak.size());
  uvs::TuneResult r;
  for (auto _ : state) uvs::Tune(o, {s}, &r);
  if (r.summary.status != uvs::TuneStatus::kSuccess) state.SkipWithError(r.summary.message.c_str());
  state.counters["start_s"] = r.summary.start_objective;
  state.counters["tuned_s"] = r.summary.best_objective;
  state.counters["speedup"] = r.summary.start_objective / r.summary.best_objective;
  state.counters["evaluations"] = r.summary.evaluations;
  state.counters["local_runs"] = r.summary.local_runs;
  state.counters["warnings"] = static_cast<double>(r.summary.warnings.size());
}
BENCHMARK(BM_TuneThesisSim2)
    ->ArgNames({"evals", "per_joint_kv", "rest_peak"})
    ->Args({300, 1, 1})
    ->Args({500, 1, 1})
    ->Args({500, 0, 1})
    ->Args({500, 1, 0})
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
