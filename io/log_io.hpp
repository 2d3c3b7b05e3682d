// Logged experiment data (shared/spec/files.md): CSV with t, q1..qn, u1,v1..up,vp; other
// columns are ignored, so a trajectory.csv of `uvs simulate` is a valid log.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "identify/identify.hpp"

namespace uvs {

struct LogReadOptions {
  bool skip_bad_rows = false;  ///< skip (count, list) bad rows instead of failing
  int every = 1;               ///< keep every N-th good row
  int max_samples = 0;         ///< 0 = all; otherwise thin evenly to at most this many
  double t_min = -std::numeric_limits<double>::infinity();  ///< s, time window
  double t_max = std::numeric_limits<double>::infinity();
  char delimiter = ',';        ///< field separator (';' and '\t' logs are common); numbers use a decimal point
};

struct LogReadReport {
  int rows_read = 0, rows_used = 0;
  std::vector<std::string> skipped;  ///< "line N: column 'K': expected E, found F"
};

/// Reads a log for a robot with n joints and p points. Throws InputError naming the file,
/// the line and the column (missing columns, non-finite values, a wrong field count, time
/// going backwards) unless skip_bad_rows, where such rows are skipped and reported.
IdentificationData ReadIdentificationLog(const std::string& path, int n, int p,
                                         const LogReadOptions& options, LogReadReport* report);

}  // namespace uvs
