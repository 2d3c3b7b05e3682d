// uvs: the command line. Thin by design: parse flags, call io and one module, print one
// line, choose the exit code (the same table for every verb; README "Exit codes").
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/inspect.hpp"
#include "io/atomic_file.hpp"
#include "io/json_io.hpp"
#include "io/scenario_io.hpp"
#include "io/sim_output.hpp"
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

  uvs::Scenario Load() const {
    if (file.empty() == preset.empty())
      throw uvs::InputError("uvs", 0, "", "a scenario file or --preset NAME (one of them)",
                            file.empty() ? "neither" : "both");
    return file.empty() ? uvs::LoadScenarioPreset(preset, overrides)
                        : uvs::LoadScenarioFile(file, overrides);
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

int RunSimulate(const ScenarioSource& src, const std::string& out, const std::string& jacobian) {
  const uvs::Scenario s = src.Load();
  PrintWarnings(s);
  uvs::SimulationOptions options;
  options.jacobian = jacobian == "fd" ? uvs::JacobianMode::kFiniteDifference : uvs::JacobianMode::kAutoDiff;
  uvs::SimulationResult result;
  uvs::Simulate(options, s, &result);
  uvs::WriteSimulationOutput(out, s, result);
  std::cout << s.name << ": " << result.summary.BriefReport() << " -> " << out << "\n";
  const uvs::SimulationStatus st = result.summary.status;
  if (st == uvs::SimulationStatus::kStopped || st == uvs::SimulationStatus::kFailed) {
    std::cerr << "uvs: " << result.summary.reason << "\n";
    return kRunStopped;
  }
  return kDone;
}

int RunPresets() {
  for (const uvs::PresetInfo& p : uvs::ScenarioPresets())
    std::cout << p.name << "\t" << p.description << "\n";
  return kDone;
}

}  // namespace

int main(int argc, char** argv) {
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
  simulate->add_option("--jacobian", sim_jacobian, "exact (autodiff) or CVODE difference quotients (fd)")
      ->check(CLI::IsMember({"autodiff", "fd"}));

  CLI::App* presets = app.add_subcommand("presets", "list the built-in scenarios");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kDone : kBadInput;
  }

  try {
    if (model->parsed()) return RunModel(model_src, q_text, dq_text, model_out);
    if (simulate->parsed()) return RunSimulate(sim_src, sim_out, sim_jacobian);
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
