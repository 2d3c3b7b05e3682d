// The sampled mode's integrators (issue 15, sim/stepper.hpp): the explicit Runge-Kutta steps
// that carry their size across the clock instants keep the accuracy of the restarted BDF
// (against reference states computed before the change at rtol 1e-11), take about one step per
// 2 ms interval, hand stiff intervals to BDF, and keep roots, peaks and crossings where BDF
// puts them.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>

#include "io/scenario_io.hpp"
#include "sim/simulate.hpp"

#ifndef UVS_TEST_DATA_DIR
#error "UVS_TEST_DATA_DIR must point at tests/sim/data"
#endif

namespace uvs {
namespace {

// ---- The stored references (tests/sim/data/sampled_reference.csv, written by the code before
// the change; its header says how).

struct ReferenceCase {
  std::string preset;
  std::vector<std::string> set;
  double error_before[3] = {0, 0, 0};  // q, dq, theta: the restarted BDF's at rtol 1e-8
  std::vector<std::vector<double>> rows;  // t, q1..q3, dq1..dq3, theta1..theta12
};

std::vector<std::string> Split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string f; std::getline(ss, f, sep);) out.push_back(f);
  return out;
}

std::map<std::string, ReferenceCase> ReadReferences() {
  std::ifstream in(std::string(UVS_TEST_DATA_DIR) + "/sampled_reference.csv");
  EXPECT_TRUE(in) << "sampled_reference.csv";
  std::map<std::string, ReferenceCase> cases;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# case ", 0) == 0) {  // "# case NAME: --preset P --set k=v ..."
      const std::size_t colon = line.find(':');
      ReferenceCase& c = cases[line.substr(7, colon - 7)];
      const std::vector<std::string> words = Split(line.substr(colon + 2), ' ');
      for (std::size_t i = 0; i + 1 < words.size(); i += 2) {
        if (words[i] == "--preset") c.preset = words[i + 1];
        if (words[i] == "--set") c.set.push_back(words[i + 1]);
      }
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> f = Split(line, ',');
    if (f[0] == "error") {
      for (int k = 0; k < 3; ++k) cases[f[1]].error_before[k] = std::stod(f[2 + k]);
      continue;
    }
    std::vector<double> row;
    for (std::size_t i = 1; i < f.size(); ++i) row.push_back(std::stod(f[i]));
    cases[f[0]].rows.push_back(row);
  }
  return cases;
}

SimulationResult RunWith(const Scenario& s, Integrator integrator) {
  SimulationOptions o;
  o.integrator = integrator;
  o.step_budget = -1;
  SimulationResult r;
  Simulate(o, s, &r);
  return r;
}

// Relative error per block (q, dq, theta) over the reference rows: max over rows of
// |x - x_ref|_inf over max over rows of |x_ref|_inf, the measure the file's `error` lines use.
std::array<double, 3> ErrorAgainst(const ReferenceCase& c, const SimulationResult& r) {
  const auto& tr = r.trajectory;
  std::map<long, std::size_t> row_at;  // t in us -> row
  for (std::size_t k = 0; k < tr.rows.size(); ++k) row_at[std::lround(tr.rows[k][0] * 1e6)] = k;
  std::array<double, 3> diff{0, 0, 0}, norm{0, 0, 0};
  const std::array<std::pair<int, int>, 3> blocks{{{1, 3}, {4, 3}, {7, 12}}};  // in the file's rows
  const std::array<std::string, 3> names{"q", "dq", "theta"};
  for (const std::vector<double>& ref : c.rows) {
    const auto it = row_at.find(std::lround(ref[0] * 1e6));
    EXPECT_NE(it, row_at.end()) << "no row at t = " << ref[0];
    if (it == row_at.end()) continue;
    for (int b = 0; b < 3; ++b) {
      for (int i = 0; i < blocks[b].second; ++i) {
        const double x = tr.rows[it->second][tr.Column(names[b] + std::to_string(i + 1))];
        const double xr = ref[blocks[b].first + i];
        diff[b] = std::max(diff[b], std::abs(x - xr));
        norm[b] = std::max(norm[b], std::abs(xr));
      }
    }
  }
  for (int b = 0; b < 3; ++b) diff[b] /= norm[b];
  return diff;
}

// Issue 15: the new integration's error against the references is at most twice the old one's.
constexpr double kErrorGrowthAllowed = 2.0;

void ExpectAsAccurateAsBefore(const std::string& name, const ReferenceCase& c, Integrator integrator) {
  std::vector<std::string> set = c.set;
  set.push_back("sim.output_period=0.5");
  const SimulationResult r = RunWith(LoadScenarioPreset(c.preset, set), integrator);
  ASSERT_EQ(r.summary.status, SimulationStatus::kNotConverged) << name << ": " << r.summary.reason;
  const std::array<double, 3> e = ErrorAgainst(c, r);
  const char* block[] = {"q", "dq", "theta"};
  for (int b = 0; b < 3; ++b)
    EXPECT_LE(e[b], kErrorGrowthAllowed * c.error_before[b])
        << name << " [" << r.summary.solver.integrator << "] " << block[b] << ": " << e[b] << " against "
        << c.error_before[b] << " before";
}

TEST(SampledIntegrators, AsAccurateAsTheRestartedBdfAgainstTheReferences) {
  const std::map<std::string, ReferenceCase> cases = ReadReferences();
  ASSERT_EQ(cases.size(), 4u);
  for (const auto& [name, c] : cases) {
    ASSERT_FALSE(c.rows.empty()) << name;
    ExpectAsAccurateAsBefore(name, c, Integrator::kAuto);
  }
  // The stiff case goes to BDF under auto; the explicit steps alone are accurate there too.
  ExpectAsAccurateAsBefore("sim2_stiff_K2", cases.at("sim2_stiff_K2"), Integrator::kRk);
}

// ---- The step pattern

long Intervals(const Scenario& s) {
  const double period = s.sim.joint_period > 0 ? std::min(s.sim.sample_period, s.sim.joint_period) : s.sim.sample_period;
  return std::lround(s.sim.duration / period);
}

TEST(SampledIntegrators, OneStepPerJointLoopIntervalOnTheExperiment) {
  const Scenario s = LoadScenarioPreset("thesis-experiment");
  for (Integrator which : {Integrator::kAuto, Integrator::kRk}) {
    const SimulationResult r = RunWith(s, which);
    // auto: the torque is held, so split (the plant's 2n numbers in the steps); rk: the whole state.
    ASSERT_EQ(r.summary.solver.integrator, which == Integrator::kAuto ? "split" : "rk");
    const double n = static_cast<double>(Intervals(s));  // 15000 intervals of 2 ms
    // The step size carries across the instants: one step per interval, and one derivative after
    // each restart, plus the few that ARKODE's Hermite dense output costs in the steps where peaks
    // are refined (55 here). rk: a Dormand-Prince step (7 stages, the last the end-of-step
    // derivative) on the whole state; split: a Zonneveld step (5 stages, FSAL too) on the plant.
    // With a cold restart (CVODE's 9 to 17 steps per interval) both would be several times larger.
    const double rhs_per_interval = which == Integrator::kAuto ? 6.0 : 8.0;
    EXPECT_LE(static_cast<double>(r.summary.solver.steps), 1.01 * n);
    EXPECT_LE(static_cast<double>(r.summary.solver.rhs_evals), (rhs_per_interval + 0.02) * n);
    EXPECT_EQ(r.summary.solver.jac_evals, 0);
    EXPECT_EQ(r.summary.solver.restarts, Intervals(s) - 1);
  }
}

TEST(SampledIntegrators, StiffIntervalsGoToBdfUnderAuto) {
  // K2 x 100 on sim2 at 2 ms: theta-hat's fastest rate ~2e5 1/s, far beyond explicit steps
  // of the interval's length; the thesis K2 stays explicit.
  const Scenario stiff = LoadScenarioPreset(
      "thesis-sim2", {"sim.duration=1", "sim.mode=sampled", "sim.sample_period=0.002", "gains.K2=0.04"});
  EXPECT_EQ(RunWith(stiff, Integrator::kAuto).summary.solver.integrator, "bdf");
  const Scenario thesis =
      LoadScenarioPreset("thesis-sim2", {"sim.duration=1", "sim.mode=sampled", "sim.sample_period=0.002"});
  EXPECT_EQ(RunWith(thesis, Integrator::kAuto).summary.solver.integrator, "rk");
  // Continuous mode: BDF (no instants to carry a step across).
  EXPECT_EQ(RunWith(LoadScenarioPreset("thesis-sim2", {"sim.duration=1"}), Integrator::kAuto).summary.solver.integrator,
            "bdf");
}

// ---- Roots, peaks and crossings at the new step pattern: where a reference integration puts
// them (BDF at rtol 1e-11). At the scenarios' rtol 1e-8 the explicit steps are within 1e-8 of
// the reference on these runs, the restarted BDF within 1.2e-6 (the torque peak of run 0): the
// tolerances below are BDF's accuracy, which the new integration must keep.
constexpr double kEventTimeTol = 2e-6;    // s; crossings are located to 1e-6 s
constexpr double kExtremeRelTol = 2e-6;

SimulationResult Reference(const Scenario& s) {
  Scenario fine = s;
  fine.sim.rtol = 1e-11;
  fine.sim.atol = 1e-13;
  return RunWith(fine, Integrator::kBdf);
}

TEST(SampledIntegrators, RootsPeaksAndCrossingsWhereTheReferencePutsThem) {
  const std::vector<std::pair<const char*, std::vector<std::string>>> runs = {
      // the image border: thesis-sim2 sampled at 2 ms, thrown upwards (point 3 leaves at 0.69 s)
      {"thesis-sim2", {"sim.duration=1", "sim.mode=sampled", "sim.sample_period=0.002",
                       "camera.image_size=[640, 600]", "task.dq0=[0, 6.0, 0]"}},
      // a crossing of the band (40 px at 1.85 s) and its peaks, sampled at 2 ms
      {"thesis-sim2", {"sim.duration=3", "sim.mode=sampled", "sim.sample_period=0.002", "sim.converged_px=40"}},
      // the experiment's two clocks (held torque, encoder differences): its q-dot peaks
      {"thesis-experiment", {"sim.duration=8", "noise.quantize=false"}},
  };
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Scenario s = LoadScenarioPreset(runs[k].first, runs[k].second);
    const SimulationResult a = Reference(s), b = RunWith(s, Integrator::kAuto);
    const std::string what = "run " + std::to_string(k) + ": " + b.summary.reason + " / reference " + a.summary.reason;
    ASSERT_EQ(b.summary.solver.integrator, k == 2 ? "split" : "rk") << what;
    EXPECT_EQ(a.summary.status, b.summary.status) << what;
    if (k == 0) {
      EXPECT_NE(b.summary.reason.find("left the image"), std::string::npos) << what;
    }
    EXPECT_NEAR(a.summary.t_final, b.summary.t_final, kEventTimeTol) << what;
    ASSERT_EQ(a.summary.convergence_time_s.has_value(), b.summary.convergence_time_s.has_value()) << what;
    if (k == 1) {
      ASSERT_TRUE(b.summary.convergence_time_s) << what;
      EXPECT_NEAR(*a.summary.convergence_time_s, *b.summary.convergence_time_s, kEventTimeTol) << what;
    }
    for (int j = 0; j < a.summary.max_abs_tau.size(); ++j) {
      EXPECT_NEAR(a.summary.max_abs_tau(j), b.summary.max_abs_tau(j), kExtremeRelTol * a.summary.max_abs_tau(j))
          << what << " tau" << j + 1;
      EXPECT_NEAR(a.summary.max_abs_dq(j), b.summary.max_abs_dq(j), kExtremeRelTol * a.summary.max_abs_dq(j))
          << what << " dq" << j + 1;
    }
    EXPECT_NEAR(a.summary.max_error_px, b.summary.max_error_px, kExtremeRelTol * a.summary.max_error_px) << what;
    EXPECT_NEAR(a.summary.min_depth, b.summary.min_depth, kExtremeRelTol * a.summary.min_depth) << what;
    // The trajectory's rows: the same times (output grid, camera instants, the last state).
    ASSERT_EQ(a.trajectory.rows.size(), b.trajectory.rows.size()) << what;
    for (std::size_t row = 0; row < a.trajectory.rows.size(); ++row)
      ASSERT_NEAR(a.trajectory.rows[row][0], b.trajectory.rows[row][0], kEventTimeTol) << what << " row " << row;
  }
}

// ---- The split integrator (torque held): theta-hat by the held law's exact flow

// Relative error per block (q, dq, theta, V-dot's integral) of r against ref, row by row (the
// same row times: the output grid and the camera instants).
std::array<double, 4> ErrorBetween(const SimulationResult& ref, const SimulationResult& r) {
  const Table& a = ref.trajectory;
  const Table& b = r.trajectory;
  EXPECT_EQ(a.rows.size(), b.rows.size());
  std::array<double, 4> diff{0, 0, 0, 0}, norm{0, 0, 0, 0};
  const std::array<std::pair<const char*, int>, 4> blocks{{{"q", 3}, {"dq", 3}, {"theta", 12}, {"Vdot_integral", 0}}};
  for (std::size_t k = 0; k < std::min(a.rows.size(), b.rows.size()); ++k) {
    for (int bl = 0; bl < 4; ++bl) {
      for (int i = 0; i < std::max(1, blocks[bl].second); ++i) {
        const std::string col = blocks[bl].first + (blocks[bl].second ? std::to_string(i + 1) : "");
        const double xr = a.rows[k][a.Column(col)];
        diff[bl] = std::max(diff[bl], std::abs(b.rows[k][b.Column(col)] - xr));
        norm[bl] = std::max(norm[bl], std::abs(xr));
      }
    }
  }
  for (int bl = 0; bl < 4; ++bl) diff[bl] /= norm[bl];
  return diff;
}

TEST(SampledIntegrators, SplitIsAsAccurateAsTheRestartedBdfOnTorqueHeldRuns) {
  // Against BDF at rtol 1e-11, the split integrator's error at the scenario's rtol is at most
  // kErrorGrowthAllowed times the restarted BDF's (today's code path, --integrator bdf), on:
  // single-rate 2 ms (spec §11: T_j = T_s), the same with K2 x 100 (theta-hat's fastest rate
  // ~1e5 1/s: no explicit step of the whole state survives 2 ms), and the experiment's two clocks
  // with encoder differences (no quantization: rounding can flip a pixel).
  const std::vector<std::pair<const char*, std::vector<std::string>>> runs = {
      {"thesis-sim2", {"sim.duration=2", "sim.mode=sampled", "sim.sample_period=0.002", "sim.joint_period=0.002",
                       "sim.output_period=0.1"}},
      {"thesis-sim2", {"sim.duration=1", "sim.mode=sampled", "sim.sample_period=0.002", "sim.joint_period=0.002",
                       "gains.K2=0.04", "sim.output_period=0.1"}},
      {"thesis-experiment", {"sim.duration=4", "noise.quantize=false", "sim.output_period=0.1"}},
  };
  for (const auto& [preset, set] : runs) {
    const Scenario s = LoadScenarioPreset(preset, set);
    const SimulationResult ref = Reference(s), split = RunWith(s, Integrator::kAuto), bdf = RunWith(s, Integrator::kBdf);
    ASSERT_EQ(split.summary.solver.integrator, "split");
    ASSERT_EQ(split.summary.status, ref.summary.status) << split.summary.reason;
    // V-dot's integral (the Lyapunov check's input) too: the flow's closed-form part and the
    // plant's quadrature together as close to the reference as BDF's one quadrature.
    const std::array<double, 4> e_split = ErrorBetween(ref, split), e_bdf = ErrorBetween(ref, bdf);
    const char* block[] = {"q", "dq", "theta", "Vdot_integral"};
    for (int b = 0; b < 4; ++b) {
      std::printf("  %s %s %s: split %.2g, bdf %.2g\n", preset, set[set.size() - 2].c_str(), block[b], e_split[b], e_bdf[b]);
      EXPECT_LE(e_split[b], kErrorGrowthAllowed * e_bdf[b])
          << preset << " " << set[set.size() - 2] << " " << block[b] << ": split " << e_split[b] << ", bdf " << e_bdf[b];
    }
  }
}

TEST(SampledIntegrators, SplitNeedsTheTorqueHeldAndAConstantGamma) {
  SimulationOptions o;
  o.integrator = Integrator::kSplit;
  SimulationResult r;
  EXPECT_THROW(Simulate(o, LoadScenarioPreset("thesis-sim2", {"sim.duration=0.1"}), &r), std::invalid_argument);
  EXPECT_THROW(Simulate(o, LoadScenarioPreset("thesis-sim2", {"sim.duration=0.1", "sim.mode=sampled"}), &r),
               std::invalid_argument);
  // Least squares: P varies inside the interval; auto keeps the whole state in the steps.
  const Scenario ls = LoadScenarioPreset("calibrating", {"sim.duration=0.2", "sim.mode=sampled", "sim.sample_period=0.01",
                                                         "sim.joint_period=0.002", "adaptation.least_squares=1e-6"});
  EXPECT_THROW(Simulate(o, ls, &r), std::invalid_argument);
  EXPECT_NE(RunWith(ls, Integrator::kAuto).summary.solver.integrator, "split");
}

}  // namespace
}  // namespace uvs
