// Internal to reports/: one output folder as its files say (Run), the JSON readers that never
// throw on hand-edited files, and the figures (report_figures.cpp) the page embeds.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/scenario.hpp"
#include "io/csv_io.hpp"
#include "reports/report.hpp"

namespace uvs::report_detail {

std::string Slurp(const std::string& path);

// The files read here may have been edited by hand: a missing key, or a value of another type
// than uvs writes, reads as null (shown as "—") or "", never as a const operator[] on a missing
// key (undefined behaviour) or a type_error.
const nlohmann::json& At(const nlohmann::json& j, const char* key);
template <class... Keys>
const nlohmann::json& At(const nlohmann::json& j, const char* key, Keys... rest) {
  return At(At(j, key), rest...);
}
std::string Text(const nlohmann::json& j, const char* key);
/// The elements of an array; nothing for anything else (a number would iterate as itself).
const nlohmann::json& Items(const nlohmann::json& j);

/// One output folder, as its files say.
struct Run {
  std::string dir, label;
  bool has_sim = false;
  nlohmann::json summary, verify, identification, tune;
  CsvTable trajectory, timeseries, residuals, evaluations;
  bool has_scenario = false;
  Scenario scenario;
  bool campaign = false;  ///< a uvs campaign folder (reports/campaign_report.hpp)
};
/// InputError when `dir` is not an output folder of uvs.
Run LoadRun(const std::string& dir);

/// A figure: data files and a gnuplot script (after its terminal and output lines).
struct Figure {
  std::string name, title;
  std::string script;
};

/// The figures of these runs, their .dat files written into fig_dir (runs overlaid: one
/// colour per run, one dash pattern per quantity, one legend to the right of the plot).
std::vector<Figure> MakeFigures(const std::vector<Run>& runs, const std::string& fig_dir,
                                const ReportOptions& options);

/// The common head of every script: terminal, output, grid, title.
std::string ScriptHead(const Figure& f, const std::string& terminal, const std::string& output);

}  // namespace uvs::report_detail
