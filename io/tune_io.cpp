#include "io/tune_io.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "io/errors.hpp"
#include "io/json_util.hpp"

namespace uvs {
namespace {

std::string Num(double v) {
  if (std::isnan(v)) return "";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}


nlohmann::json GainsJson(const Gains& g) {
  return {{"Kp", GainMatrixJson(g.Kp)}, {"Kv", GainMatrixJson(g.Kv)}, {"K1", g.K1}, {"K2", g.K2}};
}

nlohmann::json Times(const std::vector<double>& t) {
  nlohmann::json a = nlohmann::json::array();
  for (double v : t) a.push_back(JsonNumber(v));
  return a;
}

}  // namespace

EvaluationLog::EvaluationLog(const std::string& path, const std::vector<std::string>& variables, int runs)
    : path_(path), variables_(variables), runs_(runs) {
  std::ifstream in(path);
  std::string first;
  if (in && std::getline(in, first) && !first.empty()) return;  // resuming: the header is there
  std::ofstream out(path, std::ios::trunc);
  out << "index,stage";
  for (std::string v : variables_) {
    for (char& c : v)
      if (c == ' ') c = '_';
    out << "," << v;
  }
  out << ",objective,plain_objective,violation,feasible";
  for (int r = 1; r <= runs_; ++r) out << ",time_" << r;
  out << ",wall_s\n";
  if (!out) throw std::runtime_error("cannot write " + path);
}

void EvaluationLog::Append(const TuneEvaluation& e) {
  if (e.replayed) return;  // already in the file
  std::ofstream out(path_, std::ios::app);
  out << e.index << "," << e.stage;
  for (double v : e.x) out << "," << Num(v);
  out << "," << Num(e.objective) << "," << Num(e.plain_objective) << "," << Num(e.violation) << ","
      << (e.feasible ? 1 : 0);
  for (double t : e.times) out << "," << Num(t);
  out << "," << Num(e.wall_s) << "\n";
  out.flush();
}

std::vector<std::vector<double>> ReadEvaluations(const std::string& path, int variables) {
  std::vector<std::vector<double>> rows;
  std::ifstream in(path);
  if (!in) return rows;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1 || line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string item; std::getline(ss, item, ',');) f.push_back(item);
    if (!line.empty() && line.back() == ',') f.push_back("");
    if (static_cast<int>(f.size()) < 2 + variables + 4) {
      // A line cut by an interruption: the evaluation is simply done again.
      continue;
    }
    std::vector<double> row;
    for (std::size_t k = 2; k + 1 < f.size(); ++k) {  // skip index, stage; drop wall_s
      if (f[k].empty()) {
        row.push_back(NAN);
        continue;
      }
      char* end = nullptr;
      row.push_back(std::strtod(f[k].c_str(), &end));
      if (*end != '\0') throw InputError(path, lineno, "", "a number", '"' + f[k] + '"');
    }
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json TuneJson(const TuneResult& r, const std::vector<Scenario>& scenarios, const TuneOptions& o) {
  const TuneSummary& s = r.summary;
  nlohmann::json j;
  j["status"] = ToString(s.status);
  j["message"] = s.message;
  j["scenarios"] = nlohmann::json::array();
  for (const Scenario& sc : scenarios) j["scenarios"].push_back(sc.name);
  j["variables"] = s.variables;
  j["start"] = {{"gains", GainsJson(s.start_gains)}, {"objective", JsonNumber(s.start_objective)},
                {"feasible", s.start_feasible}, {"convergence_time_s", Times(s.start_times)}};
  j["best"] = {{"gains", GainsJson(s.best_gains)}, {"objective", JsonNumber(s.best_objective)},
               {"convergence_time_s", Times(s.best_times)}};
  j["constraint_margins"] = s.margins;
  j["algorithm"] = s.algorithm;
  j["aggregate"] = o.aggregate == TuneOptions::Aggregate::kMax ? "max" : "mean";
  j["evaluations"] = s.evaluations;
  j["replayed"] = s.replayed;
  j["local_runs"] = s.local_runs;
  j["warnings"] = s.warnings;
  j["wall_time_s"] = s.wall_time_s;
  j["seed"] = s.seed;
  j["horizon_s"] = o.horizon;
  j["torque_limit"] = o.torque_limit;
  j["velocity_limit"] = o.velocity_limit;
  return j;
}

}  // namespace uvs
