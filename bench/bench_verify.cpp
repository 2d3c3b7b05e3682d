// Speed of the certificate (issue 13): thesis-experiment in continuous mode (3-DOF, 3 points,
// margin 0, min depth 0.5 m). Goal: gap <= 1 % within 10 s on the 2-core CI machine; the
// counters report the gap reached, the boxes per second of the branch and bound, and the CPU
// time (the wall time depends on the machine's load).
#include <benchmark/benchmark.h>

#include "io/scenario_io.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/verify.hpp"

namespace {

void BM_CertificateThesisExperiment(benchmark::State& state) {
  const uvs::Scenario s = uvs::LoadScenarioPreset(
      "thesis-experiment", {"sim.mode=continuous", "sim.velocity=exact", "noise.quantize=false"});
  uvs::VerifyOptions o;
  o.margin_px = 0;
  o.min_depth = 0.5;
  o.certificate_budget_s = 10;
  o.certificate_gap = state.range(0) * 1e-4;
  uvs::Certificate c;
  for (auto _ : state) c = uvs::CertifyRegion(o, s);
  state.counters["c_star_lower"] = c.c_star_lower;
  state.counters["c_star_upper"] = c.c_star_upper;
  state.counters["gap_percent"] = 100 * c.gap_relative;
  state.counters["boxes"] = static_cast<double>(c.boxes_processed);
  state.counters["boxes_per_s"] = c.boxes_per_second;
  state.counters["wall_s"] = c.wall_time_s;
}
// Gap targets 1 % and 0.1 %.
BENCHMARK(BM_CertificateThesisExperiment)->Arg(100)->Arg(10)->Unit(benchmark::kMillisecond)->Iterations(1);

// The branch and bound alone, given the witness's value (E = 1.26144) as incumbent: its CPU time
// gives the boxes per CPU second.
void BM_BranchAndBoundThesisExperiment(benchmark::State& state) {
  const uvs::Scenario s = uvs::LoadScenarioPreset(
      "thesis-experiment", {"sim.mode=continuous", "sim.velocity=exact", "noise.quantize=false"});
  const uvs::BoundaryProblem bp = uvs::BoundaryProblem::FromScenario(s, 0.0, 0.5);
  const uvs::VectorNd lo = s.task.q0.array() - (M_PI + 1e-6), hi = s.task.q0.array() + (M_PI + 1e-6);
  uvs::BranchAndBoundOptions o;
  o.time_budget_s = 30;
  o.gap_target = state.range(0) * 1e-4;
  uvs::BranchAndBoundSummary sum;
  for (auto _ : state) uvs::BoundaryLowerBound(o, bp, lo, hi, 1.2614388709295958, &sum);
  state.counters["c_star_lower"] = sum.lower_bound;
  state.counters["boxes"] = static_cast<double>(sum.boxes_processed);
  state.counters["boxes_per_cpu_s"] =
      benchmark::Counter(static_cast<double>(sum.boxes_processed), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BranchAndBoundThesisExperiment)->Arg(100)->Arg(10)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
