// The campaign part of uvs report (issue 17): from a campaign folder's runs.csv and
// campaign.json, the success rate against each varied value (binned, each bin with Wilson's
// 95 % interval), the distribution of the convergence time (its empirical CDF over all runs,
// so that it ends at the success rate), and a scatter of the two most influential values
// (largest |correlation| with converging) coloured by outcome.
#pragma once

#include <string>
#include <vector>

namespace uvs {

struct CampaignFigure {
  std::string name, title, script;  ///< script: gnuplot after the terminal and output lines
};

struct CampaignSection {
  std::vector<CampaignFigure> figures;  ///< their .dat files already written in fig_dir
  std::string html, md;
  std::vector<std::string> warnings;
};

/// True when `dir` holds a campaign (campaign.json).
bool IsCampaignFolder(const std::string& dir);

/// The section of campaign folder `dir` (labelled `label`); data files go to `fig_dir`, named
/// with `prefix`. InputError when runs.csv or campaign.json is missing or bad.
CampaignSection CampaignReport(const std::string& dir, const std::string& label, const std::string& fig_dir,
                               const std::string& prefix, int bins = 8);

}  // namespace uvs
