// CSV: numbers with 17 significant digits (they read back exactly), NaN as an empty field.
#pragma once

#include <string>
#include <vector>

namespace uvs {

/// Header row, then one row per entry. NaN is written as an empty field.
std::string FormatCsv(const std::vector<std::string>& columns,
                      const std::vector<std::vector<double>>& rows);

/// A CSV file read as numbers. Empty fields read as NaN. Throws InputError (file, line,
/// column) on a row whose field count is not the header's, a NUL byte in a field, or a field
/// that is not a number, except in `text_columns` (e.g. evaluations.csv's "stage"): those
/// read as NaN in `rows` and keep their text in `text`. Every row has columns.size() entries.
struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  std::vector<std::vector<std::string>> text;  ///< per row, the text columns' fields, in text_columns order
  std::vector<int> lines;  ///< the file line of each row (1-based)
  int Column(const std::string& name) const;  ///< -1 when absent
};
/// One line's fields at `delimiter`; spaces, tabs and CRs are dropped (the logs' readers: a
/// field is a number or a name, never text with spaces).
std::vector<std::string> SplitCsv(const std::string& line, char delimiter);

CsvTable ReadCsvFile(const std::string& path, const std::vector<std::string>& text_columns = {});

}  // namespace uvs
