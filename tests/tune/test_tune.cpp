// uvs tune: faster than the thesis's gains and confirmed by re-simulation, limits respected,
// warm starts never worse, reproducible, resumable, and infeasible settings reported as such.
#include <stdexcept>

#include <gtest/gtest.h>

#include "io/scenario_io.hpp"
#include "sim/simulate.hpp"
#include "tune/tune.hpp"

namespace uvs {
namespace {

// A small fast task: a short motion of thesis-sim2 with a 2 px band; the thesis's gains take
// 1.35 s to it.
Scenario Fast(const std::vector<std::string>& extra = {}) {
  std::vector<std::string> o = {"task.desired_q=[1.52, 0.0, 0.25]", "sim.duration=10", "sim.converged_px=2"};
  o.insert(o.end(), extra.begin(), extra.end());
  return LoadScenarioPreset("thesis-sim2", o);
}

SimulationSummary Resimulate(Scenario s, const Gains& g) {
  s.gains = g;
  SimulationResult r;
  Simulate(SimulationOptions{}, s, &r);
  return r.summary;
}

TuneOptions Small(int evals = 60) {
  TuneOptions o;
  o.max_evals = evals;
  o.seed = 7;
  return o;
}

TEST(Tune, AtLeastTwiceFasterThanTheThesisGainsAndConfirmed) {
  const Scenario s = Fast();
  TuneResult r;
  Tune(Small(), {s}, &r);
  ASSERT_EQ(r.summary.status, TuneStatus::kSuccess) << r.summary.message;
  ASSERT_TRUE(r.summary.start_feasible);
  EXPECT_LT(2.0 * r.summary.best_objective, r.summary.start_objective)
      << r.summary.best_objective << " vs " << r.summary.start_objective;
  const SimulationSummary again = Resimulate(s, r.summary.best_gains);
  ASSERT_TRUE(again.convergence_time_s);
  EXPECT_DOUBLE_EQ(*again.convergence_time_s, r.summary.best_times[0]);  // the reported time, exactly
  EXPECT_EQ(r.summary.evaluations, static_cast<int>(r.evaluations.size()));
}

TEST(Tune, TorqueLimitHoldsAndALooserWarmStartIsNeverSlower) {
  const Scenario s = Fast();
  TuneOptions tight = Small();
  tight.torque_limit = {3.0, 34.0, 3.0};
  TuneResult a;
  Tune(tight, {s}, &a);
  ASSERT_EQ(a.summary.status, TuneStatus::kSuccess) << a.summary.message;
  const SimulationSummary again = Resimulate(s, a.summary.best_gains);
  for (int j = 0; j < 3; ++j) EXPECT_LE(again.max_abs_tau(j), tight.torque_limit[j] * (1 + 1e-6)) << "joint " << j;
  EXPECT_GE(a.summary.margins.at("torque"), -1e-6);
  // Looser limit, warm-started from the tight optimum.
  Scenario warm = s;
  warm.gains = a.summary.best_gains;
  TuneOptions loose = tight;
  loose.torque_limit = {6.0, 36.0, 6.0};
  TuneResult b;
  Tune(loose, {warm}, &b);
  ASSERT_EQ(b.summary.status, TuneStatus::kSuccess);
  EXPECT_LE(b.summary.best_objective, a.summary.best_objective);
}

TEST(Tune, SameSeedSameResultAndResumeEndsWhereAnUninterruptedRunEnds) {
  const Scenario s = Fast();
  TuneOptions o = Small(40);
  o.torque_limit = {3.0, 34.0, 3.0};
  TuneResult full, again;
  Tune(o, {s}, &full);
  Tune(o, {s}, &again);
  ASSERT_EQ(full.evaluations.size(), again.evaluations.size());
  EXPECT_EQ(full.summary.best_objective, again.summary.best_objective);
  for (std::size_t k = 0; k < full.evaluations.size(); ++k) EXPECT_EQ(full.evaluations[k].x, again.evaluations[k].x);
  // Interrupted after 17 evaluations (the sink throws, as a killed process stops), then resumed
  // from what it had logged.
  std::vector<std::vector<double>> logged;
  TuneResult cut;
  try {
    Tune(o, {s}, &cut, [&](const TuneEvaluation& e) {
      std::vector<double> row = e.x;
      row.insert(row.end(), {e.objective, e.plain_objective, e.violation, e.feasible ? 1.0 : 0.0});
      row.insert(row.end(), e.times.begin(), e.times.end());
      logged.push_back(row);
      if (logged.size() == 17) throw std::runtime_error("interrupted");
    });
    FAIL() << "not interrupted";
  } catch (const std::runtime_error&) {
  }
  TuneOptions resume = o;
  resume.replay = logged;
  TuneResult resumed;
  Tune(resume, {s}, &resumed);
  // At least the 17 logged ones are replayed (NLopt may ask for a point twice; the cache answers
  // every repeat), and the run follows the same path to the same end.
  EXPECT_GE(resumed.summary.replayed, 17);
  EXPECT_EQ(resumed.summary.best_objective, full.summary.best_objective);
  ASSERT_EQ(resumed.summary.evaluations, full.summary.evaluations);
  for (std::size_t k = 0; k < full.evaluations.size(); ++k) EXPECT_EQ(resumed.evaluations[k].x, full.evaluations[k].x);
}

TEST(Tune, InfeasibleLimitsEndWithAClearReport) {
  TuneOptions o = Small(20);
  o.torque_limit = {0.1};  // gravity alone needs ~32 N m on joint 2
  TuneResult r;
  Tune(o, {Fast()}, &r);
  EXPECT_EQ(r.summary.status, TuneStatus::kInfeasible);
  EXPECT_NE(r.summary.message.find("no evaluated gains met every limit"), std::string::npos) << r.summary.message;
  EXPECT_LT(r.summary.margins.at("torque"), 0.0);
}

TEST(Tune, SeveralScenariosAndSamplesAggregate) {
  TuneOptions o = Small(20);
  o.samples = 2;
  o.perturb_intrinsics_pct = 10;
  o.perturb_rotation_deg = 5;
  o.aggregate = TuneOptions::Aggregate::kMax;
  o.fixed["K2"] = 0.0;
  TuneResult r;
  Tune(o, {Fast(), Fast({"task.desired_q=[1.50, 0.02, 0.22]"})}, &r);
  EXPECT_EQ(r.summary.variables.size(), 3u);  // K2 pinned
  EXPECT_EQ(r.summary.best_gains.K2, 0.0);
  EXPECT_EQ(r.evaluations.front().times.size(), 4u);  // 2 scenarios x 2 samples
  TuneOptions bad;
  bad.fixed["K9"] = 1;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_EQ(TuneSummary{}.status, TuneStatus::kNotRun);
}

}  // namespace
}  // namespace uvs
