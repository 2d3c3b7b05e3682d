// uvs report: a self-contained convergence report (index.html, summary.md and its tables as
// LaTeX in summary.tex) of one or more
// output folders of simulate / verify / identify / tune. It reads only what those wrote and
// recomputes nothing; figures are gnuplot SVGs made from .dat/.gp files kept beside them in
// REPORT_DIR/figures, so a user can restyle and re-render them.
#pragma once

#include <string>
#include <vector>

namespace uvs {

struct ReportOptions {
  std::string gnuplot = "gnuplot";  ///< the gnuplot executable
  /// false: write each figure's .dat and .gp files but do not run gnuplot (the page then has
  /// captions and no pictures; `gnuplot NAME.gp` in figures/ renders them). The fuzz targets
  /// use it: a process per figure would make them a hundred times slower.
  bool render = true;
  int width = 720, height = 380;    ///< px of every figure
  /// Also each figure as figures/NAME.pdf (gnuplot's pdfcairo terminal, the same size at 96 px
  /// an inch), when this gnuplot has it; a warning otherwise.
  bool pdf = true;
  bool force = false;               ///< replace whatever is at the output path (else only a uvs output)
  bool IsValid(std::string* why) const;
};

enum class ReportStatus { kNotRun, kSuccess, kFailed };

struct ReportSummary {
  ReportStatus status = ReportStatus::kNotRun;
  std::string message = "not run";
  std::vector<std::string> figures;   ///< names, each with .dat, .gp, .svg in figures/
  std::vector<std::string> warnings;  ///< shown at the top of the page
  std::string BriefReport() const;
};

/// Builds REPORT_DIR from the run folders. Bad folders are InputErrors (file, what is missing);
/// a gnuplot failure is status kFailed with its message.
void MakeReport(const ReportOptions& options, const std::vector<std::string>& dirs, const std::string& out,
                ReportSummary* summary);

/// HTML-escapes user text (&, <, >, ", ').
std::string HtmlEscape(const std::string& s);

}  // namespace uvs
