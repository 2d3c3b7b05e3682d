// uvs.simulate and uvs.verify: SimulationOptions / VerifyOptions with the C++ names and defaults
// (sim/simulate.hpp, verify/verify.hpp), the run without the GIL, the result's tables as numpy.
#include <chrono>

#include <pybind11/stl.h>

#include "convert.hpp"
#include "io/errors.hpp"
#include "sim/budget.hpp"
#include "sim/sim_output.hpp"
#include "verify/verify.hpp"
#include "verify/verify_output.hpp"

namespace uvs_py {
namespace {

void CheckValid(const uvs::SimulationOptions& o, const ScenarioHandle& h, const std::string& where) {
  std::string why;
  if (!o.IsValid(&why)) throw uvs::InputError(where, 0, "", "valid options", why);
  if (o.integrator == uvs::Integrator::kSplit && !uvs::SplitApplies(h.s))
    throw uvs::InputError(h.source, 0, "integrator", uvs::kSplitNeeds, "\"split\"");
  if (const std::optional<uvs::RunSizeRefusal> r = uvs::CheckRunSize(o, h.s))
    throw uvs::InputError(h.source, 0, r->key, r->expected, r->found);
}

std::shared_ptr<SimResultHandle> Run(ScenarioPtr h, uvs::SimulationOptions o, py::object progress) {
  CheckValid(o, *h, "uvs.simulate");
  auto cb = std::make_shared<PyCallback>(PyCallback{std::move(progress), nullptr});
  o.progress = GilCallback<double, double>(cb);
  auto out = std::make_shared<SimResultHandle>();
  out->scenario = h;
  {
    py::gil_scoped_release nogil;  // CVODES runs alone; other Python threads go on
    const auto t0 = std::chrono::steady_clock::now();
    uvs::Simulate(o, h->s, &out->r);
    out->call_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  cb->Rethrow();
  return out;
}

// history.csv's table: t, q1..qn, u1, v1 .., removed_at (sim/sim_output.cpp writes the same).
uvs::Table HistoryTable(const uvs::Scenario& s, const std::vector<uvs::HistorySample>& history) {
  uvs::Table t;
  t.columns.push_back("t");
  for (int i = 1; i <= s.robot.n(); ++i) t.columns.push_back("q" + std::to_string(i));
  for (int i = 1; i <= s.features.p(); ++i) {
    t.columns.push_back("u" + std::to_string(i));
    t.columns.push_back("v" + std::to_string(i));
  }
  t.columns.push_back("removed_at");
  for (const uvs::HistorySample& h : history) {
    std::vector<double> row{h.t};
    row.insert(row.end(), h.q.data(), h.q.data() + h.q.size());
    row.insert(row.end(), h.pixels.data(), h.pixels.data() + h.pixels.size());
    row.push_back(h.removed_at);
    t.rows.push_back(std::move(row));
  }
  return t;
}

py::tuple Verify(ScenarioPtr h, std::shared_ptr<SimResultHandle> sim, const uvs::VerifyOptions& o,
                 const uvs::SimulationOptions& so) {
  std::string why;
  if (!o.IsValid(&why)) throw uvs::InputError("uvs.verify", 0, "", "valid options", why);
  if (!sim) {
    CheckValid(so, *h, "uvs.verify");
    sim = std::make_shared<SimResultHandle>();
    sim->scenario = h;
    py::gil_scoped_release nogil;
    uvs::Simulate(so, h->s, &sim->r);
  }
  uvs::VerifyReport report;
  {
    py::gil_scoped_release nogil;
    uvs::Verify(o, sim->scenario->s, sim->r, &report);
  }
  return py::make_tuple(FromJson(uvs::VerifyJson(sim->scenario->s, sim->r, report)), TableColumns(report.timeseries),
                        report.passed, report.BriefReport(), sim);
}

}  // namespace

void BindSim(py::module_& m) {
  py::class_<uvs::SimulationOptions>(m, "SimulationOptions", "sim/simulate.hpp SimulationOptions (same names, same defaults)")
      .def(py::init<>())
      .def_property("jacobian",
                    [](const uvs::SimulationOptions& o) {
                      return std::string(o.jacobian == uvs::JacobianMode::kAutoDiff ? "autodiff" : "fd");
                    },
                    [](uvs::SimulationOptions& o, const std::string& v) {
                      if (v != "autodiff" && v != "fd")
                        throw uvs::InputError("uvs.simulate", 0, "jacobian", "\"autodiff\" (exact, ceres::Jet) or \"fd\" (CVODE's difference quotients)", '"' + v + '"');
                      o.jacobian = v == "fd" ? uvs::JacobianMode::kFiniteDifference : uvs::JacobianMode::kAutoDiff;
                    }, "\"autodiff\": exact, ceres::Jet through ClosedLoopRhs; \"fd\": CVODE's internal difference quotients")
      .def_property("integrator",
                    [](const uvs::SimulationOptions& o) { return std::string(uvs::ToString(o.integrator)); },
                    [](uvs::SimulationOptions& o, const std::string& v) {
                      if (!uvs::IntegratorFromString(v, &o.integrator))
                        throw uvs::InputError("uvs.simulate", 0, "integrator", "\"auto\", \"bdf\", \"rk\" or \"split\"", '"' + v + '"');
                    }, uvs::kIntegratorHelp)
      .def_readwrite("max_steps", &uvs::SimulationOptions::max_steps, "CVODE steps over the whole run (beyond: status failed)")
      .def_readwrite("max_history_work", &uvs::SimulationOptions::max_history_work,
                     "a recorded-history run whose candidates x record_max exceed this is refused before it starts")
      .def_readwrite("max_output_rows", &uvs::SimulationOptions::max_output_rows,
                     "a run whose trajectory or history could get more rows than this is refused before it starts")
      .def_readwrite("step_budget", &uvs::SimulationOptions::step_budget,
                     "steps allowed before status budget_exceeded: > 0 a total, 0 = paced by the simulated time reached, < 0 = none")
      .def_readwrite("max_wall_time", &uvs::SimulationOptions::max_wall_time, "s of integration before budget_exceeded; 0 = no limit")
      .def_readwrite("min_depth", &uvs::SimulationOptions::min_depth, "m; \"depth reaching 0\" is detected here")
      .def_readwrite("convergence_time_tol", &uvs::SimulationOptions::convergence_time_tol, "s; crossings located on the dense output")
      .def_readwrite("record_trajectory", &uvs::SimulationOptions::record_trajectory, "false: integrate and summarize only")
      .def_readwrite("progress_interval_s", &uvs::SimulationOptions::progress_interval_s,
                     "progress(t, wall_s) is called at most every this many s of wall time");

  py::class_<uvs::VerifyOptions>(m, "VerifyOptions", "verify/verify.hpp VerifyOptions (same names, same defaults)")
      .def(py::init<>())
      .def_readwrite("strict", &uvs::VerifyOptions::strict, "sampled / noisy / delayed runs: identity and rise are checks")
      .def_readwrite("identity_factor", &uvs::VerifyOptions::identity_factor, "identity residual tolerance, x rtol (spec 7)")
      .def_readwrite("rise_factor", &uvs::VerifyOptions::rise_factor, "V rise tolerance, x rtol x V(0) (spec 7)")
      .def_readwrite("lambda_grid", &uvs::VerifyOptions::lambda_grid, "empty: 31 values, 10^-3 .. 10^3")
      .def_readwrite("psi_tol", &uvs::VerifyOptions::psi_tol, "sigma_2 / sigma_1 of psi above this (spec 9)")
      .def_readwrite("L_tol", &uvs::VerifyOptions::L_tol, "sigma_n / sigma_1 of L-hat above this: rank n")
      .def_readwrite("skew_tol", &uvs::VerifyOptions::skew_tol, "|sym(Hdot - 2C)| / |Hdot - 2C|, Hdot by differences")
      .def_readwrite("rank_noise_factor", &uvs::VerifyOptions::rank_noise_factor, "Proposition 2 on the normalized stack (spec 8)")
      .def_readwrite("rank_rel_tol", &uvs::VerifyOptions::rank_rel_tol)
      .def_readwrite("coplanar_tol", &uvs::VerifyOptions::coplanar_tol)
      .def_readwrite("tail_fraction", &uvs::VerifyOptions::tail_fraction, "the end window: this fraction of the run")
      .def_readwrite("stall_velocity", &uvs::VerifyOptions::stall_velocity, "rad/s: |qdot| below this over the window is \"at rest\"")
      .def_readwrite("stall_decrease", &uvs::VerifyOptions::stall_decrease, "at rest and the error fell by less than this (relative): stalled")
      .def_readwrite("stall_L_rel", &uvs::VerifyOptions::stall_L_rel, "|L-hat dxi| / (|L-hat| |dxi|) below this: in the invariant set")
      .def_readwrite("certificate", &uvs::VerifyOptions::certificate, "certified region: continuous mode with image_size only")
      .def_readwrite("margin_px", &uvs::VerifyOptions::margin_px, "image border margin")
      .def_readwrite("min_depth", &uvs::VerifyOptions::min_depth, "m")
      .def_readwrite("starts", &uvs::VerifyOptions::starts, "Ipopt starts per constraint surface, at scales 0.03 .. 1 rad from q0")
      .def_readwrite("seed", &uvs::VerifyOptions::seed)
      .def_readwrite("certificate_budget_s", &uvs::VerifyOptions::certificate_budget_s,
                     "wall time of the whole certificate (Ipopt + branch and bound)")
      .def_readwrite("certificate_gap", &uvs::VerifyOptions::certificate_gap, "the branch and bound stops at this relative gap");

  py::class_<SimResultHandle, std::shared_ptr<SimResultHandle>>(m, "SimulationResultHandle")
      .def_property_readonly("summary", [](const SimResultHandle& h) { return FromJson(uvs::SummaryJson(h.scenario->s, h.r)); })
      .def_property_readonly("trajectory", [](const SimResultHandle& h) { return TableColumns(h.r.trajectory); })
      .def_property_readonly("history", [](const SimResultHandle& h) { return TableColumns(HistoryTable(h.scenario->s, h.r.history)); })
      .def_property_readonly("cpp_call_s", [](const SimResultHandle& h) { return h.call_s; },
                             "wall time of the C++ Simulate call alone (s)")
      .def_property_readonly("status", [](const SimResultHandle& h) { return std::string(uvs::ToString(h.r.summary.status)); })
      .def_property_readonly("brief", [](const SimResultHandle& h) { return h.r.summary.BriefReport(); })
      .def_property_readonly("theta_true", [](const SimResultHandle& h) { return Vec(h.r.theta_true); })
      .def_property_readonly("theta_hat0", [](const SimResultHandle& h) { return Vec(h.r.theta_hat0); })
      .def_property_readonly("scenario", [](const SimResultHandle& h) { return std::const_pointer_cast<ScenarioHandle>(h.scenario); })
      .def("write", [](const SimResultHandle& h, const std::string& dir, bool force) {
             uvs::WriteSimulationOutput(dir, h.scenario->s, h.r, nlohmann::json::object(), force);
           }, py::arg("dir"), py::arg("force") = false,
           "Writes the folder `uvs simulate -o DIR` writes (trajectory.csv, history.csv, summary.json, scenario.toml)");

  m.def("_simulate", [](std::shared_ptr<ScenarioHandle> h, const uvs::SimulationOptions& o, py::object progress) {
          return Run(h, o, std::move(progress));
        });
  m.def("_verify", [](std::shared_ptr<ScenarioHandle> h, std::shared_ptr<SimResultHandle> sim, const uvs::VerifyOptions& o,
                      const uvs::SimulationOptions& so) { return Verify(h, std::move(sim), o, so); },
        py::arg("scenario"), py::arg("result").none(true), py::arg("options"), py::arg("simulation"));
}

}  // namespace uvs_py
