#include "reports/report.hpp"
#include "reports/campaign_report.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/format.hpp"
#include "io/csv_io.hpp"
#include "io/errors.hpp"
#include "io/output_dir.hpp"
#include "io/scenario_io.hpp"

namespace uvs {
namespace fs = std::filesystem;
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

nlohmann::json ReadJson(const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(Slurp(path));
  } catch (const std::exception& e) {
    throw InputError(path, 0, "", "a JSON file", e.what());
  }
  if (!j.is_object()) throw InputError(path, 0, "", "a JSON object", std::string("a JSON ") + j.type_name());
  return j;
}

// The files read here may have been edited by hand: a missing key, or a value of another type
// than uvs writes, reads as null (shown as "—") or "", never as a const operator[] on a missing
// key (undefined behaviour) or a type_error.
const nlohmann::json& At(const nlohmann::json& j, const char* key) {
  static const nlohmann::json null;
  if (!j.is_object()) return null;
  const auto it = j.find(key);
  return it == j.end() ? null : *it;
}
template <class... Keys>
const nlohmann::json& At(const nlohmann::json& j, const char* key, Keys... rest) {
  return At(At(j, key), rest...);
}
std::string Text(const nlohmann::json& j, const char* key) {
  const nlohmann::json& v = At(j, key);
  return v.is_string() ? v.get<std::string>() : "";
}
// The elements of an array; nothing for anything else (a number would iterate as itself).
const nlohmann::json& Items(const nlohmann::json& j) {
  static const nlohmann::json empty = nlohmann::json::array();
  return j.is_array() ? j : empty;
}

std::string Num(const nlohmann::json& v, int prec = 6) {
  if (!v.is_number()) return v.is_null() ? "—" : HtmlEscape(v.dump());
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v.get<double>());
  return buf;
}

// A number, or a (nested) array of numbers as "[a, b]" / "[[a, b], [c, d]]".
std::string JsonText(const nlohmann::json& v) {
  if (!v.is_array()) return Num(v);
  std::string s;
  for (const auto& e : v) s += (s.empty() ? "" : ", ") + JsonText(e);
  return "[" + s + "]";
}

// One output folder, as its files say.
struct Run {
  std::string dir, label;
  bool has_sim = false;
  nlohmann::json summary, verify, identification, tune;
  CsvTable trajectory, timeseries, residuals, evaluations;
  bool has_scenario = false;
  Scenario scenario;
  bool campaign = false;  ///< a uvs campaign folder (reports/campaign_report.hpp)
};

Run LoadRun(const std::string& dir) {
  Run r;
  r.dir = dir;
  auto exists = [&](const char* f) { return fs::exists(fs::path(dir) / f); };
  if (!fs::is_directory(dir)) throw InputError(dir, 0, "", "an output folder of uvs", "no such folder");
  if (exists("summary.json")) {
    r.has_sim = true;
    r.summary = ReadJson(dir + "/summary.json");
    if (r.summary.contains("verify")) r.verify = At(r.summary, "verify");
  }
  if (exists("trajectory.csv")) r.trajectory = ReadCsvFile(dir + "/trajectory.csv");
  if (exists("scenario.toml")) {
    r.scenario = LoadScenarioFile(dir + "/scenario.toml");
    r.has_scenario = true;
  }
  if (exists("verify.json")) r.verify = ReadJson(dir + "/verify.json");
  if (exists("timeseries.csv")) r.timeseries = ReadCsvFile(dir + "/timeseries.csv");
  if (exists("identification.json")) r.identification = ReadJson(dir + "/identification.json");
  if (exists("residuals.csv")) r.residuals = ReadCsvFile(dir + "/residuals.csv");
  if (exists("tune.json")) r.tune = ReadJson(dir + "/tune.json");
  if (exists("evaluations.csv")) r.evaluations = ReadCsvFile(dir + "/evaluations.csv", {"stage"});
  r.campaign = IsCampaignFolder(dir);
  if (!r.has_sim && r.identification.is_null() && r.tune.is_null() && r.verify.is_null() && !r.campaign)
    throw InputError(dir, 0, "", "summary.json, verify.json, identification.json, tune.json or campaign.json",
                     "none of them");
  std::string name = r.has_scenario ? r.scenario.name : fs::path(dir).filename().string();
  r.label = name + " (" + fs::path(dir).filename().string() + ")";
  return r;
}

// A figure: data files and a gnuplot script, rendered to SVG.
struct Figure {
  std::string name, title;
  std::string script;  // after the terminal and output lines
};

// A gnuplot single-quoted string: no escapes are processed there; a quote is doubled.
std::string GnuplotString(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += '\'';
    out += c;
  }
  return out + "'";
}

// Writes columns of a table (by name) to a .dat file; NaN as "NaN" (gnuplot skips it).
bool WriteDat(const std::string& path, const CsvTable& t, const std::vector<std::string>& cols,
              const std::vector<std::function<double(const std::vector<double>&)>>& extra = {}) {
  std::vector<int> idx;
  for (const std::string& c : cols) {
    const int k = t.Column(c);
    if (k < 0) return false;
    idx.push_back(k);
  }
  std::ofstream out(path);
  out << "#";
  for (const std::string& c : cols) out << " " << c;
  out << "\n";
  char buf[40];
  for (const std::vector<double>& row : t.rows) {
    for (std::size_t i = 0; i < idx.size(); ++i) {
      const double v = idx[i] < static_cast<int>(row.size()) ? row[idx[i]] : NAN;
      std::snprintf(buf, sizeof buf, "%.10g", v);
      out << (i ? " " : "") << (std::isnan(v) ? "NaN" : buf);
    }
    for (const auto& f : extra) {
      const double v = f(row);
      std::snprintf(buf, sizeof buf, "%.10g", v);
      out << " " << (std::isnan(v) ? "NaN" : buf);
    }
    out << "\n";
  }
  return true;
}

std::string Palette(int k) {
  static const char* c[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  return c[k % 8];
}

}  // namespace

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

bool ReportOptions::IsValid(std::string* why) const {
  if (width < 100 || height < 100) {
    if (why) *why = "figures need at least 100 x 100 px";
    return false;
  }
  return true;
}

std::string ReportSummary::BriefReport() const {
  std::ostringstream os;
  os << (status == ReportStatus::kSuccess ? "success" : status == ReportStatus::kFailed ? "failed" : "not run")
     << ": " << figures.size() << " figures, " << warnings.size() << " warnings";
  if (status == ReportStatus::kFailed) os << " (" << message << ")";
  return os.str();
}

void MakeReport(const ReportOptions& options, const std::vector<std::string>& dirs, const std::string& out,
                ReportSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ReportOptions: " + why);
  *summary = ReportSummary{};
  std::vector<Run> runs;
  for (const std::string& d : dirs) runs.push_back(LoadRun(d));

  OutputDir od(out, "report", options.force);
  fs::create_directory(od.Path("figures"));
  const std::string fig_dir = od.Path("figures");
  std::vector<Figure> figures;

  // ---- Warnings first, where nobody misses them.
  for (const Run& r : runs) {
    if (r.has_sim) {
      const std::string st = Text(r.summary, "status");
      if (st != "converged")
        summary->warnings.push_back(r.label + ": " + st + " — " + Text(r.summary, "reason"));
    }
    if (!r.verify.is_null()) {
      for (const auto& c : Items(At(r.verify, "checks")))
        if (Text(c, "verdict") == "fail")
          summary->warnings.push_back(r.label + ": verify check " + Text(c, "name") + " failed (" +
                                      Num(At(c, "value")) + " against " + Num(At(c, "tolerance")) + ")");
      const std::string state = Text(At(r.verify, "diagnosis"), "state");
      if (state == "stalled") summary->warnings.push_back(r.label + ": stalled — " + Text(At(r.verify, "diagnosis"), "note"));
    }
    if (!r.identification.is_null() && Text(r.identification, "status") != "success")
      summary->warnings.push_back(r.label + ": identification " + Text(r.identification, "status") + " — " +
                                  Text(r.identification, "message"));
    if (!r.tune.is_null() && Text(r.tune, "status") != "success")
      summary->warnings.push_back(r.label + ": tuning " + Text(r.tune, "status") + " — " + Text(r.tune, "message"));
    if (!r.tune.is_null() && r.tune.contains("warnings"))
      for (const auto& w : Items(At(r.tune, "warnings")))
        summary->warnings.push_back(r.label + ": tuning — " + (w.is_string() ? w.get<std::string>() : w.dump()));
  }

  // ---- Figures from the trajectories (runs overlaid).
  auto sim_runs = [&] {
    std::vector<const Run*> v;
    for (const Run& r : runs)
      if (!r.trajectory.rows.empty() && r.has_scenario) v.push_back(&r);
    return v;
  }();
  auto dat = [&](const std::string& fig, int k) { return fig + "_" + std::to_string(k) + ".dat"; };
  if (!sim_runs.empty()) {
    Figure vel{"joint_velocities", "Joint velocities", ""}, err{"image_errors", "Image errors", ""},
        par{"parameter_errors", "Errors of the estimated camera parameters", ""},
        path{"image_paths", "Feature paths on the image plane", ""},
        lyap{"lyapunov", "Lyapunov function and its decrease", ""}, tq{"torques", "Joint torques", ""};
    std::string pv, pe, pp, pl, pt, pa;
    int color = 0;
    double width = 0, height = 0;
    for (std::size_t k = 0; k < sim_runs.size(); ++k) {
      const Run& r = *sim_runs[k];
      const Scenario& s = r.scenario;
      const int n = s.robot.n(), p = s.features.p();
      const std::string lab = GnuplotString(r.label);
      std::vector<std::string> cols{"t"};
      for (int j = 1; j <= n; ++j) cols.push_back("dq" + std::to_string(j));
      WriteDat(fig_dir + "/" + dat(vel.name, k), r.trajectory, cols);
      for (int j = 1; j <= n; ++j)
        pv += std::string(pv.empty() ? "" : ", ") + "'" + dat(vel.name, k) + "' using 1:" + std::to_string(j + 1) +
              " with lines lc rgb '" + Palette(color + j - 1) + "' dt " + std::to_string(k + 1) + " title " +
              GnuplotString(r.label + " dq" + std::to_string(j));
      cols = {"t"};
      for (int i = 1; i <= p; ++i) {
        cols.push_back("eu" + std::to_string(i));
        cols.push_back("ev" + std::to_string(i));
      }
      WriteDat(fig_dir + "/" + dat(err.name, k), r.trajectory, cols);
      for (int c = 0; c < 2 * p; ++c)
        pe += std::string(pe.empty() ? "" : ", ") + "'" + dat(err.name, k) + "' using 1:" + std::to_string(c + 2) +
              " with lines lc rgb '" + Palette(c) + "' dt " + std::to_string(k + 1) + " title " +
              GnuplotString(r.label + " " + cols[c + 1]);
      // Estimated minus true intrinsics (the decomposition columns), and the angle in degrees.
      const Intrinsics K = s.camera.K;
      const double truth[] = {K.au, K.av, K.u0, K.v0};
      const char* names[] = {"au_hat", "av_hat", "u0_hat", "v0_hat"};
      std::vector<std::function<double(const std::vector<double>&)>> extra;
      for (int c = 0; c < 4; ++c) {
        const int col = r.trajectory.Column(names[c]);
        const double tv = truth[c];
        extra.push_back([col, tv](const std::vector<double>& row) { return col >= 0 ? row[col] - tv : NAN; });
      }
      const int ca = r.trajectory.Column("theta_angle");
      extra.push_back([ca](const std::vector<double>& row) { return ca >= 0 ? row[ca] * 180 / M_PI : NAN; });
      WriteDat(fig_dir + "/" + dat(par.name, k), r.trajectory, {"t"}, extra);
      const char* pn[] = {"au_hat - au", "av_hat - av", "u0_hat - u0", "v0_hat - v0"};
      for (int c = 0; c < 4; ++c)
        pp += std::string(pp.empty() ? "" : ", ") + "'" + dat(par.name, k) + "' using 1:" + std::to_string(c + 2) +
              " with lines lc rgb '" + Palette(c) + "' dt " + std::to_string(k + 1) + " title " +
              GnuplotString(r.label + " " + pn[c]);
      pp += ", '" + dat(par.name, k) + "' using 1:6 axes x1y2 with lines lw 2 lc rgb '#000000' dt " +
            std::to_string(k + 1) + " title " + GnuplotString(r.label + " angle(theta-hat, theta) [deg]");
      // Paths: u, v of each feature; start and desired marked.
      cols.clear();
      for (int i = 1; i <= p; ++i) {
        cols.push_back("u" + std::to_string(i));
        cols.push_back("v" + std::to_string(i));
      }
      WriteDat(fig_dir + "/" + dat(path.name, k), r.trajectory, cols);
      {
        std::ofstream m(fig_dir + "/" + path.name + "_marks_" + std::to_string(k) + ".dat");
        const std::vector<double>& first = r.trajectory.rows.front();
        // A column the file lacks (found by fuzz/fuzz_trajectory: it was read at index -1) or
        // a short row: no mark for that point.
        const auto at = [&](const std::string& c) {
          const int k = r.trajectory.Column(c);
          return k >= 0 && k < static_cast<int>(first.size()) ? first[k] : NAN;
        };
        for (int i = 1; i <= p; ++i) {
          const std::string s = std::to_string(i);
          const double u = at("u" + s), v = at("v" + s), du = at("eu" + s), dv = at("ev" + s);
          if (std::isnan(u) || std::isnan(v) || std::isnan(du) || std::isnan(dv)) continue;
          m << u << " " << v << " " << u - du << " " << v - dv << "\n";  // start, desired
        }
      }
      for (int i = 0; i < p; ++i)
        pa += std::string(pa.empty() ? "" : ", ") + "'" + dat(path.name, k) + "' using " + std::to_string(2 * i + 1) +
              ":" + std::to_string(2 * i + 2) + " with lines lc rgb '" + Palette(i) + "' dt " + std::to_string(k + 1) +
              " title " + GnuplotString(r.label + " point " + std::to_string(i + 1));
      pa += ", '" + path.name + "_marks_" + std::to_string(k) + ".dat' using 1:2 with points pt 7 ps 1 lc rgb '#000000' title " +
            GnuplotString(k == 0 ? "start" : "") + ", '" + path.name + "_marks_" + std::to_string(k) +
            ".dat' using 3:4 with points pt 6 ps 1.5 lw 2 lc rgb '#d62728' title " + GnuplotString(k == 0 ? "desired" : "");
      if (s.camera.has_image_size) {
        width = std::max<double>(width, s.camera.width);
        height = std::max<double>(height, s.camera.height);
      }
      // V and -Vdot on a log scale.
      WriteDat(fig_dir + "/" + dat(lyap.name, k), r.trajectory, {"t", "V", "Vdot_expected"});
      pl += std::string(pl.empty() ? "" : ", ") + "'" + dat(lyap.name, k) + "' using 1:2 with lines lw 2 lc rgb '" +
            Palette(2 * k) + "' title " + GnuplotString(r.label + " V") + ", '" + dat(lyap.name, k) +
            "' using 1:(-$3) with lines lc rgb '" + Palette(2 * k + 1) + "' title " + GnuplotString(r.label + " -Vdot");
      cols = {"t"};
      for (int j = 1; j <= n; ++j) cols.push_back("tau" + std::to_string(j));
      WriteDat(fig_dir + "/" + dat(tq.name, k), r.trajectory, cols);
      for (int j = 1; j <= n; ++j)
        pt += std::string(pt.empty() ? "" : ", ") + "'" + dat(tq.name, k) + "' using 1:" + std::to_string(j + 1) +
              " with lines lc rgb '" + Palette(j - 1) + "' dt " + std::to_string(k + 1) + " title " +
              GnuplotString(r.label + " tau" + std::to_string(j));
      color += n;
    }
    // Torque limits, where a tuning run in the same report set them.
    for (const Run& r : runs)
      if (!r.tune.is_null())
        for (const auto& lim : Items(At(r.tune, "torque_limit"))) {
          if (!lim.is_number()) continue;
          const double L = lim.get<double>();
          pt += ", " + std::to_string(L) + " with lines lc rgb '#7f7f7f' dt 4 title 'limit', " + std::to_string(-L) +
                " with lines lc rgb '#7f7f7f' dt 4 notitle";
        }
    vel.script = "set xlabel 't [s]'\nset ylabel 'qdot [rad/s]'\nplot " + pv + "\n";
    err.script = "set xlabel 't [s]'\nset ylabel 'xi - xi_d [px]'\nplot " + pe + "\n";
    par.script = "set xlabel 't [s]'\nset ylabel 'estimated - true [px]'\nset y2label 'angle [deg]'\nset y2tics\n"
                 "set ytics nomirror\nplot " + pp + "\n";
    std::string border;
    if (width > 0)
      border = "set object 1 rect from 0,0 to " + std::to_string(width) + "," + std::to_string(height) +
               " fs empty border lc rgb '#000000' lw 2\nset xrange [-0.05*" + std::to_string(width) + ":1.05*" +
               std::to_string(width) + "]\nset yrange [1.05*" + std::to_string(height) + ":-0.05*" +
               std::to_string(height) + "]\n";
    else
      border = "set yrange [*:*] reverse\n";
    path.script = "set xlabel 'u [px]'\nset ylabel 'v [px]'\nset size ratio -1\n" + border + "plot " + pa + "\n";
    lyap.script = "set xlabel 't [s]'\nset logscale y\nset format y '%.0e'\nplot " + pl + "\n";
    tq.script = "set xlabel 't [s]'\nset ylabel 'tau [N m]'\nplot " + pt + "\n";
    for (Figure* f : {&vel, &err, &par, &path, &lyap, &tq}) figures.push_back(*f);
  }
  // Ranks and sigma ratios (verify's timeseries.csv).
  {
    std::string pr;
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const Run& r = runs[k];
      if (r.timeseries.rows.empty()) continue;
      WriteDat(fig_dir + "/" + dat("ranks", k), r.timeseries,
               {"t", "psi_sigma_ratio", "L_sigma_ratio", "sigma_ratio_Y", "Mbar_sigma_ratio"});
      const char* names[] = {"sigma2/sigma1 of psi", "sigma_n/sigma_1 of L-hat", "sigma11/sigma1 of Y", "sigma_min/sigma_max of M-bar-hat"};
      for (int c = 0; c < 4; ++c)
        pr += std::string(pr.empty() ? "" : ", ") + "'" + dat("ranks", k) + "' using 1:" + std::to_string(c + 2) +
              " with lines lc rgb '" + Palette(c) + "' dt " + std::to_string(k + 1) + " title " +
              GnuplotString(r.label + " " + names[c]);
    }
    if (!pr.empty())
      figures.push_back({"ranks", "Rank conditions over time (singular value ratios)",
                         "set xlabel 't [s]'\nset logscale y\nset format y '%.0e'\nplot " + pr + "\n"});
  }
  // Identification residuals; tuning objective.
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Run& r = runs[k];
    if (!r.residuals.rows.empty()) {
      WriteDat(fig_dir + "/" + dat("identify_residuals", k), r.residuals, {"sample", "norm", "weight"});
      figures.push_back({"identify_residuals_" + std::to_string(k), "Reprojection residuals per sample: " + r.label,
                         "set xlabel 'sample'\nset ylabel '|residual| [px]'\nset logscale y\nplot '" +
                             dat("identify_residuals", k) + "' using 1:2 with points pt 7 ps 0.3 title 'residual'\n"});
    }
    if (!r.evaluations.rows.empty()) {
      WriteDat(fig_dir + "/" + dat("tune_objective", k), r.evaluations, {"index", "objective", "feasible"});
      figures.push_back({"tune_objective_" + std::to_string(k), "Tuning objective over evaluations: " + r.label,
                         "set xlabel 'evaluation'\nset ylabel 'objective [s]'\nset logscale y\nplot '" +
                             dat("tune_objective", k) + "' using 1:($3 > 0 ? $2 : 1/0) with points pt 7 title 'feasible', '" +
                             dat("tune_objective", k) + "' using 1:($3 > 0 ? 1/0 : $2) with points pt 1 title 'infeasible'\n"});
    }
  }

  // Campaigns: their own section (success rates, convergence-time CDF, scatter).
  std::vector<CampaignSection> campaigns(runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    if (!runs[k].campaign) continue;
    campaigns[k] = CampaignReport(runs[k].dir, runs[k].label, fig_dir, "campaign_" + std::to_string(k));
    for (const CampaignFigure& f : campaigns[k].figures) figures.push_back({f.name, f.title, f.script});
    for (const std::string& w : campaigns[k].warnings) summary->warnings.push_back(w);
  }

  // ---- Render every figure with gnuplot (the scripts stay in figures/ for re-rendering).
  for (const Figure& f : figures) {
    const std::string gp = f.name + ".gp";
    std::ofstream s(fig_dir + "/" + gp);
    s << "# " << f.title << " (uvs report). Re-render: gnuplot " << gp << "\n"
      << "set terminal svg size " << options.width << "," << options.height
      << " dynamic noenhanced font 'sans,11' background '#ffffff'\n"
      << "set output '" << f.name << ".svg'\nset grid\nset key below box\nset title "
      << GnuplotString(f.title) << "\n"
      << f.script;
    s.close();
    if (!options.render) continue;
    const std::string cmd = "cd '" + fig_dir + "' && " + options.gnuplot + " " + gp + " 2> " + f.name + ".log";
    if (std::system(cmd.c_str()) != 0) {
      summary->status = ReportStatus::kFailed;
      summary->message = "gnuplot failed on " + gp + ": " + Slurp(fig_dir + "/" + f.name + ".log");
      return;
    }
    fs::remove(fig_dir + "/" + f.name + ".log");
    summary->figures.push_back(f.name);
  }

  // ---- The page and summary.md, with the numbers the runs wrote.
  std::ostringstream html, md;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>uvs report</title>\n<style>"
          "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
          "th{background:#eee}td.l,th.l{text-align:left}.warn{background:#fff3cd;border:1px solid #e0a800;padding:.6em 1em}"
          ".pass{color:#1a7f37}.fail{color:#cf222e;font-weight:bold}figure{margin:1.5em 0}</style></head><body>\n";
  html << "<h1>uvs report</h1>\n";
  md << "# uvs report\n\n";
  if (!summary->warnings.empty()) {
    html << "<div class=\"warn\" id=\"warnings\"><strong>Warnings</strong><ul>";
    md << "**Warnings**\n\n";
    for (const std::string& w : summary->warnings) {
      html << "<li>" << HtmlEscape(w) << "</li>";
      md << "- " << w << "\n";
    }
    html << "</ul></div>\n";
    md << "\n";
  }
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Run& r = runs[k];
    html << "<h2>" << HtmlEscape(r.label) << "</h2>\n";
    md << "## " << r.label << "\n\n";
    html << campaigns[k].html;
    md << campaigns[k].md;
    if (r.has_scenario) {
      const Scenario& s = r.scenario;
      html << "<p>" << HtmlEscape(s.description) << "</p>\n";
      if (!s.description.empty()) md << s.description << "\n\n";
      const std::string g = "Kp = " + FormatGain(s.gains.Kp) + ", Kv = " + FormatGain(s.gains.Kv) +
                            ", K1 = " + Num(s.gains.K1) + ", K2 = " + Num(s.gains.K2);
      html << "<p>Gains: " << g << "; mode " << (s.sim.mode == SimMode::kContinuous ? "continuous" : "sampled")
           << ", band " << s.sim.converged_px << " px</p>\n";
      md << "Gains: " << g << "\n\n";
    }
    if (r.has_sim) {
      const nlohmann::json& m = r.summary;
      const std::vector<std::pair<std::string, std::string>> rows = {
          {"status", HtmlEscape(Text(m, "status"))},
          {"convergence_time_s", Num(At(m, "convergence_time_s"), 9)},
          {"final_error_px", Num(At(m, "final_error_px"), 9)},
          {"max_error_px", Num(At(m, "max_error_px"), 9)},
          {"max_torque", Num(At(m, "max_torque"), 9)},
          {"theta_angle_deg", Num(At(m, "theta_angle_deg"), 9)},
          {"steps", Num(At(m, "solver", "steps"), 12)},
          {"rhs_evals", Num(At(m, "solver", "rhs_evals"), 12)},
          {"jac_evals", Num(At(m, "solver", "jac_evals"), 12)},
          {"wall_time_s", Num(At(m, "wall_time_s"), 6)}};
      html << "<table class=\"summary\"><tr><th class=\"l\">simulation</th><th>value</th></tr>";
      md << "| simulation | value |\n|---|---|\n";
      for (const auto& [k, v] : rows) {
        html << "<tr><td class=\"l\">" << k << "</td><td id=\"" << HtmlEscape(r.label) << ":" << k << "\">" << v << "</td></tr>";
        md << "| " << k << " | " << v << " |\n";
      }
      html << "</table>\n";
      md << "\n";
    }
    if (!r.verify.is_null()) {
      html << "<table><tr><th class=\"l\">verify check</th><th class=\"l\">verdict</th><th>value</th><th>tolerance</th>"
              "<th>t_worst</th></tr>";
      md << "| verify check | verdict | value | tolerance | t_worst |\n|---|---|---|---|---|\n";
      for (const auto& c : Items(At(r.verify, "checks"))) {
        const std::string v = Text(c, "verdict");
        html << "<tr><td class=\"l\">" << HtmlEscape(Text(c, "name")) << "</td><td class=\"l "
             << (v == "pass" ? "pass" : v == "fail" ? "fail" : "") << "\">" << HtmlEscape(v) << "</td><td>"
             << Num(At(c, "value")) << "</td><td>" << Num(At(c, "tolerance")) << "</td><td>" << Num(At(c, "t_worst")) << "</td></tr>";
        md << "| " << Text(c, "name") << " | " << v << " | " << Num(At(c, "value")) << " | " << Num(At(c, "tolerance"))
           << " | " << Num(At(c, "t_worst")) << " |\n";
      }
      html << "</table>\n<p>Diagnosis: <b>" << HtmlEscape(Text(At(r.verify, "diagnosis"), "state")) << "</b> — "
           << HtmlEscape(Text(At(r.verify, "diagnosis"), "note")) << "</p>\n";
      md << "\nDiagnosis: " << Text(At(r.verify, "diagnosis"), "state") << "\n\n";
    }
    if (!r.identification.is_null()) {
      const nlohmann::json& id = r.identification;
      html << "<table><tr><th class=\"l\">identified</th><th>value</th><th>std</th><th>true</th></tr>";
      md << "| identified | value | std | true |\n|---|---|---|---|\n";
      for (const char* k : {"au", "av", "u0", "v0", "skew"}) {
        const nlohmann::json& est = At(id, "camera", "intrinsics", k);
        // identification.json keeps est - true when the scenario had a [camera]
        nlohmann::json truth;
        if (id.contains("truth") && est.is_number() && At(id, "truth", "intrinsics_error", k).is_number())
          truth = est.get<double>() - At(id, "truth", "intrinsics_error", k).get<double>();
        html << "<tr><td class=\"l\">" << k << "</td><td>" << Num(est, 9) << "</td><td>" << Num(At(id, "intrinsics_std", k))
             << "</td><td>" << Num(truth, 9) << "</td></tr>";
        md << "| " << k << " | " << Num(est, 9) << " | " << Num(At(id, "intrinsics_std", k)) << " | " << Num(truth, 9) << " |\n";
      }
      html << "</table>\n";
      md << "\n";
    }
    if (!r.tune.is_null()) {
      html << "<p>Tuning: " << HtmlEscape(Text(r.tune, "message")) << "</p>\n";
      md << "Tuning: " << Text(r.tune, "message") << "\n\n";
      // Start and tuned gains side by side; a per-joint Kv as its list.
      const auto text = [](const nlohmann::json& v) { return JsonText(v); };
      html << "<table><tr><th>gain</th><th>start</th><th>tuned</th></tr>";
      md << "| gain | start | tuned |\n|---|---|---|\n";
      const nlohmann::json& g0 = At(r.tune, "start", "gains");
      const nlohmann::json& g1 = At(r.tune, "best", "gains");
      for (const char* k : {"Kp", "Kv", "K1", "K2"}) {
        if (!g0.contains(k) || !g1.contains(k)) continue;
        html << "<tr><td>" << k << "</td><td>" << text(g0[k]) << "</td><td>" << text(g1[k]) << "</td></tr>";
        md << "| " << k << " | " << text(g0[k]) << " | " << text(g1[k]) << " |\n";
      }
      html << "<tr><td>convergence time (s)</td><td>" << text(At(r.tune, "start", "convergence_time_s")) << "</td><td>"
           << text(At(r.tune, "best", "convergence_time_s")) << "</td></tr></table>\n";
      md << "| convergence time (s) | " << text(At(r.tune, "start", "convergence_time_s")) << " | "
         << text(At(r.tune, "best", "convergence_time_s")) << " |\n\n";
    }
  }
  html << "<h2>Figures</h2>\n";
  for (const Figure& f : figures) {
    if (!options.render) continue;
    std::string svg = Slurp(fig_dir + "/" + f.name + ".svg");
    const auto start = svg.find("<svg");
    if (start != std::string::npos) svg = svg.substr(start);
    html << "<figure id=\"fig-" << f.name << "\">" << svg << "<figcaption>" << HtmlEscape(f.title)
         << " (figures/" << f.name << ".gp)</figcaption></figure>\n";
  }
  html << "</body></html>\n";
  od.Write("index.html", html.str());
  od.Write("summary.md", md.str());
  od.Commit();
  summary->status = ReportStatus::kSuccess;
  summary->message = "written";
}

}  // namespace uvs
