// uvs simulate: the closed loop integrated (sim/), its folder written (trajectory.csv,
// history.csv, summary.json, scenario.toml), optionally verified on the way.
#include <cstdio>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "core/format.hpp"
#include "sim/sim_output.hpp"
#include "verify/verify_output.hpp"
#include "verify/verify.hpp"

namespace uvs_cli {
namespace {

struct SimulateArgs {
  ScenarioSource src;
  std::string out, jacobian = "autodiff", integrator = "auto";
  bool verify = false, force = false;
  RunLimits limits;
};

uvs::SimulationOptions SimulationOptionsOf(const SimulateArgs& a, const uvs::Scenario& s) {
  uvs::SimulationOptions options;
  a.limits.ApplyTo(&options);
  CheckRunSize(a.src, options, s);
  options.jacobian = a.jacobian == "fd" ? uvs::JacobianMode::kFiniteDifference : uvs::JacobianMode::kAutoDiff;
  uvs::IntegratorFromString(a.integrator, &options.integrator);  // CLI11 checked the name
  if (options.integrator == uvs::Integrator::kSplit && !uvs::SplitApplies(s))
    throw uvs::InputError("--integrator split", 0, "", uvs::kSplitNeeds,
                          std::string("sim.mode = \"") + (s.sim.mode == uvs::SimMode::kSampled ? "sampled" : "continuous") +
                              "\", sim.joint_period = " + uvs::FormatSig(s.sim.joint_period, 6) +
                              ", adaptation.least_squares = " + uvs::FormatSig(s.adaptation.least_squares, 6));
  return options;
}

int RunSimulate(const SimulateArgs& a) {
  CheckOutput(a.out, a.force);
  const uvs::Scenario s = a.src.Load();
  PrintWarnings(s);
  uvs::SimulationOptions options = SimulationOptionsOf(a, s);
  // A run past 2 s of wall time says where it is, once a second (a 2 ms camera over 40 s).
  options.progress = [&s](double t, double wall) {
    if (wall < 2.0) return;
    const double T = s.sim.duration;
    std::fprintf(stderr, "uvs: simulate %s: t = %.2f of %.2f s (%.0f %%), %.0f s elapsed, about %.0f s left\n",
                 s.name.c_str(), t, T, 100.0 * t / T, wall, t > 0 ? wall * (T - t) / t : 0.0);
  };
  uvs::SimulationResult result;
  uvs::Simulate(options, s, &result);
  nlohmann::json extra = nlohmann::json::object();
  if (a.verify) {
    uvs::VerifyReport report;
    uvs::Verify(uvs::VerifyOptions{}, s, result, &report);
    extra["verify"] = uvs::VerifyJson(s, result, report);
    std::cerr << uvs::VerifyTable(report);
  }
  uvs::WriteSimulationOutput(a.out, s, result, extra, a.force);
  std::cout << s.name << ": " << result.summary.BriefReport() << " -> " << a.out << "\n";
  const uvs::SimulationStatus st = result.summary.status;
  if (RunDidNotFinish(st)) {
    std::cerr << "uvs: " << result.summary.reason << "\n";
    return kRunStopped;
  }
  return kDone;
}

}  // namespace

Verb AddSimulateVerb(CLI::App* app) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* simulate = app->add_subcommand(
      "simulate", "integrate the closed loop (CVODES, ARKODE) and write trajectory.csv, history.csv, summary.json, scenario.toml");
  a->src.AddTo(simulate);
  simulate->add_option("-o,--output", a->out, "output folder (replaced atomically; only a uvs output)")->required();
  simulate->add_flag("--force", a->force, "replace whatever is at the -o path, even if uvs did not write it");
  simulate->add_flag("--verify", a->verify, "also run uvs verify and put its results in summary.json");
  simulate->add_option("--jacobian", a->jacobian, "bdf: exact (autodiff) or CVODE difference quotients (fd)")
      ->check(CLI::IsMember({"autodiff", "fd"}));
  simulate->add_option("--integrator", a->integrator, uvs::kIntegratorHelp)
      ->check(CLI::IsMember({"auto", "bdf", "rk", "split"}));
  a->limits.AddTo(simulate);
  return {simulate, [a] { return RunSimulate(*a); }, nullptr};
}

}  // namespace uvs_cli
