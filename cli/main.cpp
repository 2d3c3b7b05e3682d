// uvs: the command line. Thin by design: parse flags, call io and one module, print one
// line, choose the exit code (the same table for every verb; README "Exit codes").
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <thread>
#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <glog/logging.h>

#include "core/inspect.hpp"
#include "io/atomic_file.hpp"
#include "io/json_io.hpp"
#include "io/scenario_io.hpp"
#include "io/identify_output.hpp"
#include "io/log_io.hpp"
#include "io/sim_output.hpp"
#include "reports/report.hpp"
#include "io/tune_io.hpp"
#include "tune/tune.hpp"
#include "io/verify_output.hpp"
#include "sim/simulate.hpp"

namespace {

enum ExitCode {
  kDone = 0,            ///< done (a simulation ran, converged or not; verify: all checks passed)
  kCheckFailed = 1,     ///< a verify check failed
  kBadInput = 2,        ///< bad input
  kRunStopped = 3,      ///< a run stopped or failed (solver, depth, field of view)
  kNotIdentifiable = 4, ///< rank too low
  kInfeasible = 5,      ///< infeasible tuning
};

/// Where a command's scenario comes from: a file or --preset, with --set overrides.
struct ScenarioSource {
  std::string file, preset;
  std::vector<std::string> overrides;

  void AddTo(CLI::App* cmd) {
    cmd->add_option("scenario", file, "scenario file (TOML, see shared/spec/files.md)");
    cmd->add_option("--preset", preset, "a built-in scenario (see `uvs presets`)");
    cmd->add_option("--set", overrides, "override a scenario value: section.key=value")
        ->type_name("KEY=VALUE");
  }

  uvs::Scenario Load(uvs::ScenarioNeeds needs = uvs::ScenarioNeeds::kFull) const {
    if (file.empty() == preset.empty())
      throw uvs::InputError("uvs", 0, "", "a scenario file or --preset NAME (one of them)",
                            file.empty() ? "neither" : "both");
    return file.empty() ? uvs::LoadScenarioPreset(preset, overrides, needs)
                        : uvs::LoadScenarioFile(file, overrides, needs);
  }
};

/// "1,2,3" -> a vector of n numbers; InputError naming the flag otherwise.
uvs::VectorNd ParseJointList(const std::string& flag, const std::string& text, int n) {
  std::vector<double> v;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(x))
      throw uvs::InputError(flag, 0, "", std::to_string(n) + " comma-separated numbers", '"' + text + '"');
    v.push_back(x);
  }
  if (static_cast<int>(v.size()) != n)
    throw uvs::InputError(flag, 0, "", std::to_string(n) + " comma-separated numbers (one per joint)",
                          std::to_string(v.size()) + " in \"" + text + "\"");
  return Eigen::Map<Eigen::VectorXd>(v.data(), n);
}

void PrintWarnings(const uvs::Scenario& s) {
  for (const std::string& w : s.warnings) std::cerr << "uvs: warning: " << w << "\n";
}

int RunModel(const ScenarioSource& src, const std::string& q_text, const std::string& dq_text,
             const std::string& out) {
  const uvs::Scenario s = src.Load();
  PrintWarnings(s);
  const int n = s.robot.n();
  const uvs::VectorNd q = q_text.empty() ? s.task.q0 : ParseJointList("--q", q_text, n);
  const uvs::VectorNd dq = dq_text.empty() ? s.task.dq0 : ParseJointList("--dq", dq_text, n);
  const std::string json = uvs::ModelSnapshotToJson(uvs::Inspect(s, q, dq));
  if (out.empty()) {
    std::cout << json;
  } else {
    uvs::WriteFileAtomic(out, json);
    std::cout << "model of " << s.name << " written to " << out << "\n";
  }
  return kDone;
}

int RunSimulate(const ScenarioSource& src, const std::string& out, const std::string& jacobian,
                bool verify) {
  const uvs::Scenario s = src.Load();
  PrintWarnings(s);
  uvs::SimulationOptions options;
  options.jacobian = jacobian == "fd" ? uvs::JacobianMode::kFiniteDifference : uvs::JacobianMode::kAutoDiff;
  uvs::SimulationResult result;
  uvs::Simulate(options, s, &result);
  nlohmann::json extra = nlohmann::json::object();
  if (verify) {
    uvs::VerifyReport report;
    uvs::Verify(uvs::VerifyOptions{}, s, result, &report);
    extra["verify"] = uvs::VerifyJson(s, result, report);
    std::cerr << uvs::VerifyTable(report);
  }
  uvs::WriteSimulationOutput(out, s, result, extra);
  std::cout << s.name << ": " << result.summary.BriefReport() << " -> " << out << "\n";
  const uvs::SimulationStatus st = result.summary.status;
  if (st == uvs::SimulationStatus::kStopped || st == uvs::SimulationStatus::kFailed) {
    std::cerr << "uvs: " << result.summary.reason << "\n";
    return kRunStopped;
  }
  return kDone;
}

struct IdentifyArgs {
  std::string log, out, loss = "huber", compare;
  ScenarioSource src;
  uvs::LogReadOptions read;
  uvs::IdentifyOptions options;
};

int RunIdentify(IdentifyArgs a) {
  const uvs::Scenario s = a.src.Load(uvs::ScenarioNeeds::kRobotFeatures);
  PrintWarnings(s);
  uvs::LogReadReport report;
  const uvs::IdentificationData data =
      uvs::ReadIdentificationLog(a.log, s.robot.n(), s.features.p(), a.read, &report);
  for (const std::string& skipped : report.skipped) std::cerr << "uvs: skipped " << skipped << "\n";
  std::optional<uvs::OnlineEstimate> online;
  if (!a.compare.empty()) online = uvs::ReadOnlineEstimate(a.compare);
  uvs::IdentifyOptions options = a.options;
  options.loss = a.loss == "cauchy" ? uvs::RobustLoss::kCauchy
                 : a.loss == "none" ? uvs::RobustLoss::kNone : uvs::RobustLoss::kHuber;
  std::optional<uvs::Vector12d> truth;
  if (s.has_camera) truth = s.camera.Theta();
  uvs::IdentifyResult result;
  uvs::Identify(options, s.robot, s.features, data, truth, &result);
  for (const std::string& w : result.summary.warnings) std::cerr << "uvs: warning: " << w << "\n";
  uvs::WriteIdentificationOutput(a.out, result, report, truth, online,
                                 s.camera.has_image_size ? s.camera.width : 0,
                                 s.camera.has_image_size ? s.camera.height : 0);
  std::cout << a.log << ": " << result.summary.BriefReport() << " -> " << a.out << "\n";
  switch (result.summary.status) {
    case uvs::IdentifyStatus::kNotIdentifiable:
      std::cerr << "uvs: " << result.summary.message << "\n";
      return kNotIdentifiable;
    case uvs::IdentifyStatus::kFailed:
      std::cerr << "uvs: " << result.summary.message << "\n";
      return kRunStopped;
    default:
      return kDone;
  }
}

struct VerifyArgs {
  ScenarioSource src;
  std::string trajectory, out;
  uvs::VerifyOptions options;
};

int RunVerify(const VerifyArgs& a) {
  std::string why;
  if (!a.options.IsValid(&why)) throw uvs::InputError("uvs verify", 0, "", "valid options", why);
  uvs::Scenario s;
  uvs::SimulationResult sim;
  if (!a.trajectory.empty()) {
    if (!a.src.file.empty() || !a.src.preset.empty())
      throw uvs::InputError("uvs verify", 0, "", "a scenario, --preset or --trajectory (one of them)", "more than one");
    uvs::StoredSimulation st = uvs::ReadSimulationOutput(a.trajectory);
    s = st.scenario;
    sim = st.result;
  } else {
    s = a.src.Load();
    PrintWarnings(s);
    uvs::Simulate(uvs::SimulationOptions{}, s, &sim);
  }
  uvs::VerifyReport report;
  uvs::Verify(a.options, s, sim, &report);
  if (!a.out.empty()) uvs::WriteVerifyOutput(a.out, s, sim, report);
  std::cout << uvs::VerifyTable(report);
  return report.passed ? kDone : kCheckFailed;
}

struct TuneArgs {
  std::vector<std::string> files, presets, overrides, fix;
  std::string out, resume, aggregate, algorithm, torque, velocity;
  std::optional<int> samples, max_evals, threads, local_starts;
  std::optional<unsigned> seed;
  std::optional<double> perturb_intrinsics, perturb_rotation, horizon, max_time, image_margin, min_depth, decades,
      global_fraction, local_xtol;
  bool lyapunov = false, per_joint_kv = false;
};

std::vector<double> ParseList(const std::string& flag, const std::string& text) {
  std::vector<double> v;
  std::string t = text;
  for (char& c : t)
    if (c == '[' || c == ']') c = ' ';
  std::stringstream ss(t);
  for (std::string item; std::getline(ss, item, ',');) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    while (end && *end == ' ') ++end;
    if (item.find_first_not_of(' ') == std::string::npos || *end != '\0' || !std::isfinite(x))
      throw uvs::InputError(flag, 0, "", "comma-separated numbers", '"' + text + '"');
    v.push_back(x);
  }
  return v;
}

// Options from the first scenario's [tune] table, then from the flags (which win).
uvs::TuneOptions TuneOptionsFrom(const TuneArgs& a, const uvs::Scenario& s) {
  uvs::TuneOptions o;
  const auto& t = s.tune;
  auto num = [&](const char* key, auto* dst) {
    if (t.count(key)) *dst = static_cast<std::decay_t<decltype(*dst)>>(ParseList(std::string("[tune] ") + key, t.at(key)).at(0));
  };
  auto unquote = [](std::string v) {
    if (v.size() >= 2 && v.front() == '"') v = v.substr(1, v.size() - 2);
    return v;
  };
  if (t.count("torque_limit")) o.torque_limit = ParseList("[tune] torque_limit", t.at("torque_limit"));
  if (t.count("velocity_limit")) o.velocity_limit = ParseList("[tune] velocity_limit", t.at("velocity_limit"));
  num("horizon", &o.horizon);
  num("max_evals", &o.max_evals);
  num("max_time", &o.max_time);
  num("seed", &o.seed);
  num("samples", &o.samples);
  num("perturb_intrinsics", &o.perturb_intrinsics_pct);
  num("perturb_rotation", &o.perturb_rotation_deg);
  num("decades", &o.decades);
  num("local_starts", &o.local_starts);
  num("global_fraction", &o.global_fraction);
  num("local_xtol", &o.local_xtol);
  if (t.count("image_margin")) o.image_margin_px = ParseList("[tune] image_margin", t.at("image_margin")).at(0);
  if (t.count("min_depth")) o.min_depth = ParseList("[tune] min_depth", t.at("min_depth")).at(0);
  if (t.count("lyapunov")) o.lyapunov = t.at("lyapunov") == "true";
  if (t.count("per_joint_kv")) o.per_joint_kv = t.at("per_joint_kv") == "true";
  if (t.count("aggregate")) o.aggregate = unquote(t.at("aggregate")) == "max" ? uvs::TuneOptions::Aggregate::kMax
                                                                                : uvs::TuneOptions::Aggregate::kMean;
  std::vector<std::string> fix = a.fix;
  if (t.count("fix")) fix.insert(fix.begin(), unquote(t.at("fix")));
  std::string algorithm = a.algorithm.empty() && t.count("algorithm") ? unquote(t.at("algorithm")) : a.algorithm;
  // flags
  if (!a.torque.empty()) o.torque_limit = ParseList("--torque-limit", a.torque);
  if (!a.velocity.empty()) o.velocity_limit = ParseList("--velocity-limit", a.velocity);
  if (a.horizon) o.horizon = *a.horizon;
  if (a.max_evals) o.max_evals = *a.max_evals;
  if (a.max_time) o.max_time = *a.max_time;
  if (a.seed) o.seed = *a.seed;
  if (a.samples) o.samples = *a.samples;
  if (a.threads) o.threads = *a.threads;
  if (a.perturb_intrinsics) o.perturb_intrinsics_pct = *a.perturb_intrinsics;
  if (a.perturb_rotation) o.perturb_rotation_deg = *a.perturb_rotation;
  if (a.image_margin) o.image_margin_px = *a.image_margin;
  if (a.min_depth) o.min_depth = *a.min_depth;
  if (a.decades) o.decades = *a.decades;
  if (a.local_starts) o.local_starts = *a.local_starts;
  if (a.global_fraction) o.global_fraction = *a.global_fraction;
  if (a.local_xtol) o.local_xtol = *a.local_xtol;
  if (a.lyapunov) o.lyapunov = true;
  if (a.per_joint_kv) o.per_joint_kv = true;
  if (a.aggregate == "max") o.aggregate = uvs::TuneOptions::Aggregate::kMax;
  if (a.aggregate == "mean") o.aggregate = uvs::TuneOptions::Aggregate::kMean;
  for (const std::string& f : fix) {
    const auto eq = f.find('=');
    if (eq == std::string::npos) throw uvs::InputError("--fix", 0, "", "GAIN=VALUE (e.g. K2=0)", '"' + f + '"');
    o.fixed[f.substr(0, eq)] = ParseList("--fix", f.substr(eq + 1)).at(0);
  }
  if (!algorithm.empty()) {
    const auto comma = algorithm.find(',');
    o.global_algorithm = algorithm.substr(0, comma);
    if (comma != std::string::npos) o.local_algorithm = algorithm.substr(comma + 1);
  }
  const int n = s.robot.n();
  for (const auto* lim : {&o.torque_limit, &o.velocity_limit})
    if (!lim->empty() && lim->size() != 1 && static_cast<int>(lim->size()) != n)
      throw uvs::InputError("uvs tune", 0, "", "one limit or one per joint (" + std::to_string(n) + ")",
                            std::to_string(lim->size()) + " values");
  std::string why;
  if (!o.IsValid(&why)) throw uvs::InputError("uvs tune", 0, "", "valid options", why);
  return o;
}

int RunTune(const TuneArgs& a) {
  std::vector<uvs::Scenario> scenarios;
  for (const std::string& f : a.files) scenarios.push_back(uvs::LoadScenarioFile(f, a.overrides));
  for (const std::string& p : a.presets) scenarios.push_back(uvs::LoadScenarioPreset(p, a.overrides));
  if (scenarios.empty()) throw uvs::InputError("uvs tune", 0, "", "at least one scenario or --preset", "none");
  for (const uvs::Scenario& s : scenarios) PrintWarnings(s);
  for (const uvs::Scenario& s : scenarios)
    if (s.robot.n() != scenarios[0].robot.n())
      throw uvs::InputError(s.name, 0, "", "the same robot in every scenario", "another joint count");
  uvs::TuneOptions o = TuneOptionsFrom(a, scenarios[0]);
  const std::string dir = a.resume.empty() ? a.out : a.resume;
  if (dir.empty()) throw uvs::InputError("uvs tune", 0, "", "-o DIR or --resume DIR", "neither");
  std::filesystem::create_directories(dir);
  const std::string log_path = dir + "/evaluations.csv";
  // The variables' count fixes the columns; runs = scenarios x samples.
  const int runs = static_cast<int>(scenarios.size()) * std::max(1, o.samples);
  int nvar = (o.fixed.count("Kp") ? 0 : 1) + (o.fixed.count("Kv") ? 0 : (o.per_joint_kv ? scenarios[0].robot.n() : 1)) +
             (o.fixed.count("K1") ? 0 : 1) + (o.fixed.count("K2") ? 0 : 1);
  if (!a.resume.empty()) o.replay = uvs::ReadEvaluations(log_path, nvar);
  else std::remove(log_path.c_str());
  std::vector<std::string> vars;
  for (int i = 0; i < nvar; ++i) vars.push_back("x" + std::to_string(i + 1));
  uvs::EvaluationLog log(log_path, vars, runs);
  const bool tty = isatty(2);
  int lines = 0;
  o.progress = [&](const std::string& line) {
    if (tty) {
      std::cerr << "\r" << line << "\033[K" << (line.empty() ? "" : "") << std::flush;
    } else if (!line.empty() && ++lines % 10 == 1) {
      std::cerr << "uvs tune: " << line << "\n";
    }
  };
  for (const uvs::Scenario& s : scenarios)
    for (const std::string& w : uvs::TorqueLimitWarnings(o, s)) std::cerr << "uvs tune: warning: " << w << "\n";
  uvs::TuneResult result;
  uvs::Tune(o, scenarios, &result, [&](const uvs::TuneEvaluation& e) { log.Append(e); });
  if (tty) std::cerr << "\n";
  uvs::Scenario tuned = scenarios[0];
  tuned.gains = result.summary.best_gains;
  // The convergence time reported is over the horizon: the file reproduces it.
  if (o.horizon > 0) tuned.sim.duration = o.horizon;
  uvs::WriteFileAtomic(dir + "/tuned.toml", uvs::ScenarioToToml(tuned));
  uvs::WriteFileAtomic(dir + "/tune.json", uvs::TuneJson(result, scenarios, o).dump(2) + "\n");
  std::cout << result.summary.BriefReport() << " -> " << dir << "\n";
  if (result.summary.status == uvs::TuneStatus::kInfeasible) {
    std::cerr << "uvs: " << result.summary.message << "\n";
    return kInfeasible;
  }
  return kDone;
}

int RunReport(const std::vector<std::string>& dirs, const std::string& out) {
  uvs::ReportSummary summary;
  uvs::MakeReport(uvs::ReportOptions{}, dirs, out, &summary);
  if (summary.status != uvs::ReportStatus::kSuccess) {
    std::cerr << "uvs: " << summary.message << "\n";
    return kRunStopped;
  }
  std::cout << summary.BriefReport() << " -> " << out << "/index.html\n";
  return kDone;
}

int RunPresets() {
  for (const uvs::PresetInfo& p : uvs::ScenarioPresets())
    std::cout << p.name << "\t" << p.description << "\n";
  return kDone;
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres logs through glog; its messages would break the one-line output. Errors reach the
  // user through the summaries instead.
  FLAGS_minloglevel = 3;
  CLI::App app{"uvs: adaptive visual servoing with an uncalibrated camera"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "uvs 0.1.0");

  ScenarioSource model_src;
  std::string q_text, dq_text, model_out;
  CLI::App* model = app.add_subcommand(
      "model", "print H, G, C*qdot, the tool pose and every feature's position, depth and pixel as JSON");
  model_src.AddTo(model);
  model->add_option("--q", q_text, "joint angles q1,q2,.. in rad (default: task.q0)");
  model->add_option("--dq", dq_text, "joint velocities in rad/s (default: task.dq0)");
  model->add_option("-o,--output", model_out, "write the JSON to this file instead of stdout");

  ScenarioSource sim_src;
  std::string sim_out, sim_jacobian = "autodiff";
  CLI::App* simulate = app.add_subcommand(
      "simulate", "integrate the closed loop (CVODES) and write trajectory.csv, history.csv, summary.json, scenario.toml");
  sim_src.AddTo(simulate);
  simulate->add_option("-o,--output", sim_out, "output folder (replaced atomically)")->required();
  bool sim_verify = false;
  simulate->add_flag("--verify", sim_verify, "also run uvs verify and put its results in summary.json");
  simulate->add_option("--jacobian", sim_jacobian, "exact (autodiff) or CVODE difference quotients (fd)")
      ->check(CLI::IsMember({"autodiff", "fd"}));

  IdentifyArgs id;
  id.options.num_threads = std::max(1u, std::thread::hardware_concurrency());
  CLI::App* identify = app.add_subcommand(
      "identify", "identify theta up to scale from a log (t, q1..qn, u1,v1..): linear SVD, then Ceres");
  identify->add_option("log", id.log, "CSV log (a trajectory.csv of uvs simulate is one)")->required();
  identify->add_option("--scenario", id.src.file, "scenario with [robot] and [features] ([camera]: ground truth)");
  identify->add_option("--preset", id.src.preset, "a built-in scenario for the robot and features");
  identify->add_option("--set", id.src.overrides, "override a scenario value: section.key=value");
  identify->add_option("-o,--output", id.out, "output folder (replaced atomically)")->required();
  identify->add_option("--every", id.read.every, "use every N-th row")->check(CLI::PositiveNumber);
  identify->add_option("--max-samples", id.read.max_samples, "thin evenly to at most this many samples")
      ->check(CLI::NonNegativeNumber);
  identify->add_option("--t-min", id.read.t_min, "time window start (s)");
  identify->add_option("--t-max", id.read.t_max, "time window end (s)");
  identify->add_option("--loss", id.loss, "robust loss")->check(CLI::IsMember({"huber", "cauchy", "none"}));
  identify->add_option("--loss-scale", id.options.loss_scale, "robust loss scale (px)")->check(CLI::PositiveNumber);
  identify->add_flag("--allow-rank-deficient", id.options.allow_rank_deficient,
                     "go on when rank Y < 11 (exit code 0 instead of 4)");
  identify->add_flag("--skip-bad-rows", id.read.skip_bad_rows, "skip, count and list bad rows");
  identify->add_option("--compare", id.compare, "a simulation output folder: its theta-hat(T) beside the offline one");
  identify->add_option("--threads", id.options.num_threads, "Ceres threads (default: all cores)")->check(CLI::PositiveNumber);

  VerifyArgs va;
  CLI::App* verify = app.add_subcommand(
      "verify", "check the Lyapunov identity, the rank conditions, diagnose convergence and certify a region");
  va.src.AddTo(verify);
  verify->add_option("--trajectory", va.trajectory, "a simulation output folder to check instead of running one");
  verify->add_option("-o,--output", va.out, "write verify.json and timeseries.csv here");
  verify->add_flag("--strict", va.options.strict, "sampled/noisy/delayed runs: the identity and V's rise are checks");
  verify->add_option("--margin", va.options.margin_px, "certificate: image border margin (px)");
  verify->add_option("--min-depth", va.options.min_depth, "certificate: minimum depth (m)");
  verify->add_option("--starts", va.options.starts, "certificate: Ipopt starts per constraint surface (scales 0.03 .. 1 rad)");
  verify->add_option("--certificate-budget", va.options.certificate_budget_s,
                     "certificate: wall time in seconds (the proven bound holds whenever it stops)");
  verify->add_option("--certificate-gap", va.options.certificate_gap,
                     "certificate: stop at this relative gap between the proven bound and the witness");
  verify->add_option("--seed", va.options.seed, "certificate: seed of the start grid");
  verify->add_flag("!--no-certificate", va.options.certificate, "skip the certified region");

  TuneArgs ta;
  CLI::App* tune = app.add_subcommand("tune", "tune Kp, Kv, K1, K2 for convergence time (NLopt over simulations)");
  tune->add_option("scenarios", ta.files, "scenario files (all get the same gains; the first is written back)");
  tune->add_option("--preset", ta.presets, "built-in scenarios");
  tune->add_option("--set", ta.overrides, "override a value in every scenario: section.key=value");
  tune->add_option("-o,--output", ta.out, "output folder: evaluations.csv, tuned.toml, tune.json");
  tune->add_option("--resume", ta.resume, "continue the run in this folder by replaying its evaluations.csv");
  tune->add_option("--aggregate", ta.aggregate, "over scenarios and samples")->check(CLI::IsMember({"mean", "max"}));
  tune->add_option("--samples", ta.samples, "perturbed initial estimates per scenario");
  tune->add_option("--perturb-intrinsics", ta.perturb_intrinsics, "+- PCT on au, av, u0, v0");
  tune->add_option("--perturb-rotation", ta.perturb_rotation, "a random rotation of up to DEG on R-hat");
  tune->add_option("--torque-limit", ta.torque, "|tau_j| limits, N m (one, or one per joint)");
  tune->add_option("--velocity-limit", ta.velocity, "|qdot_j| limits, rad/s");
  tune->add_option("--image-margin", ta.image_margin, "features stay this many px inside the image");
  tune->add_option("--min-depth", ta.min_depth, "minimum depth (m)");
  tune->add_flag("--lyapunov", ta.lyapunov, "the Lyapunov identity check must pass");
  tune->add_option("--horizon", ta.horizon, "simulated seconds per evaluation (default: the scenario's duration)");
  tune->add_flag("--per-joint-kv", ta.per_joint_kv, "one Kv per joint");
  tune->add_option("--fix", ta.fix, "pin a gain, e.g. --fix K2=0");
  tune->add_option("--decades", ta.decades, "search box: start +- this many decades");
  tune->add_option("--algorithm", ta.algorithm, "GLOBAL[,LOCAL], e.g. GN_CRS2_LM,LN_COBYLA or GN_ISRES,LN_BOBYQA");
  tune->add_option("--max-evals", ta.max_evals, "evaluations over both stages");
  tune->add_option("--global-fraction", ta.global_fraction, "share of --max-evals for the global stage (default 0.6)");
  tune->add_option("--local-xtol", ta.local_xtol, "decades: a local run ends when its steps are this small (default 1e-3)");
  tune->add_option("--local-starts", ta.local_starts, "local runs at most (default 0: as many as the evaluations allow)");
  tune->add_option("--max-time", ta.max_time, "wall seconds");
  tune->add_option("--seed", ta.seed, "seed of the global stage and of the perturbations");
  tune->add_option("--threads", ta.threads, "parallel simulations per evaluation (default: all cores)");

  std::vector<std::string> report_dirs;
  std::string report_out;
  CLI::App* report = app.add_subcommand("report", "an HTML page and summary.md of simulate/verify/identify/tune outputs");
  report->add_option("dirs", report_dirs, "output folders (several: overlaid and compared)")->required();
  report->add_option("-o,--output", report_out, "report folder: index.html, summary.md, figures/")->required();

  CLI::App* presets = app.add_subcommand("presets", "list the built-in scenarios");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kDone : kBadInput;
  }

  try {
    if (model->parsed()) return RunModel(model_src, q_text, dq_text, model_out);
    if (simulate->parsed()) return RunSimulate(sim_src, sim_out, sim_jacobian, sim_verify);
    if (verify->parsed()) return RunVerify(va);
    if (identify->parsed()) return RunIdentify(id);
    if (tune->parsed()) return RunTune(ta);
    if (report->parsed()) return RunReport(report_dirs, report_out);
    if (presets->parsed()) return RunPresets();
  } catch (const uvs::InputError& e) {
    std::cerr << "uvs: error: " << e.what() << "\n";
    return kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "uvs: error: " << e.what() << "\n";
    return kRunStopped;
  }
  return kBadInput;
}
