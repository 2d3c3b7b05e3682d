#include "io/csv_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "io/errors.hpp"

namespace uvs {

std::vector<std::string> SplitCsv(const std::string& line, char delimiter) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : line) {
    if (c == delimiter) {
      f.push_back(cur);
      cur.clear();
    } else if (c != '\r' && c != ' ' && c != '\t') {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}


std::string FormatCsv(const std::vector<std::string>& columns,
                      const std::vector<std::vector<double>>& rows) {
  std::string out;
  for (std::size_t i = 0; i < columns.size(); ++i) out += (i ? "," : "") + columns[i];
  out += "\n";
  char buf[40];
  for (const auto& row : rows) {
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (i) out += ',';
      if (std::isnan(row[i])) continue;
      std::snprintf(buf, sizeof buf, "%.17g", row[i]);
      out += buf;
    }
    out += "\n";
  }
  return out;
}

int CsvTable::Column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

CsvTable ReadCsvFile(const std::string& path, const std::vector<std::string>& text_columns) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "a readable CSV file", "cannot open it");
  CsvTable t;
  std::string line;
  int lineno = 0;
  std::vector<int> text_index;  // column of each text column, -1 when absent
  auto split = [](const std::string& s) {
    std::vector<std::string> f;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) f.push_back(item);
    if (!s.empty() && s.back() == ',') f.push_back("");
    return f;
  };
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (t.columns.empty()) {
      t.columns = split(line);
      for (const std::string& name : text_columns) text_index.push_back(t.Column(name));
      continue;
    }
    if (line.empty()) continue;
    const std::vector<std::string> f = split(line);
    // A short or long row (a cut last line) would be read past its end by every user.
    if (f.size() != t.columns.size())
      throw InputError(path, lineno, "", std::to_string(t.columns.size()) + " fields, as the header",
                       std::to_string(f.size()) + " fields");
    std::vector<double> row(f.size());
    std::vector<std::string> text(text_index.size());
    for (std::size_t k = 0; k < text_index.size(); ++k)
      if (text_index[k] >= 0 && text_index[k] < static_cast<int>(f.size())) text[k] = f[text_index[k]];
    for (std::size_t i = 0; i < f.size(); ++i) {
      if (f[i].find('\0') != std::string::npos)
        throw InputError(path, lineno, t.columns[i], "a field without NUL bytes", "a NUL byte in \"" + f[i] + '"');
      const bool is_text = std::find(text_index.begin(), text_index.end(), static_cast<int>(i)) != text_index.end();
      if (f[i].empty() || is_text) {
        row[i] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      char* end = nullptr;
      row[i] = std::strtod(f[i].c_str(), &end);
      if (*end != '\0') throw InputError(path, lineno, t.columns[i], "a number", '"' + f[i] + '"');
    }
    t.rows.push_back(std::move(row));
    t.text.push_back(std::move(text));
    t.lines.push_back(lineno);
  }
  return t;
}

}  // namespace uvs
