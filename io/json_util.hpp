// Eigen vectors and matrices as JSON arrays (rows of arrays); non-finite values as null.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/format.hpp"

namespace uvs {

/// A JSON file's text. Invalid UTF-8 (a name or a skipped log row with stray bytes) becomes
/// U+FFFD instead of throwing when the file is written, after all the work.
inline std::string JsonFileText(const nlohmann::json& j) {
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

inline nlohmann::json JsonNumber(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

template <class Derived> nlohmann::json JsonArray(const Eigen::MatrixBase<Derived>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(JsonNumber(v(i)));
  return a;
}

template <class Derived> nlohmann::json JsonRows(const Eigen::MatrixBase<Derived>& M) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < M.rows(); ++r) a.push_back(JsonArray(M.row(r)));
  return a;
}

/// A gain matrix as a scenario file would say it (core/format.hpp ShapeOf): a number, its
/// diagonal, or its rows.
template <class Derived> nlohmann::json GainMatrixJson(const Eigen::MatrixBase<Derived>& M) {
  if (M.size() == 0) return nlohmann::json();
  switch (ShapeOf(M)) {
    case GainShape::kScalar: return JsonNumber(M(0, 0));
    case GainShape::kDiagonal: return JsonArray(M.diagonal());
    case GainShape::kFull: break;
  }
  return JsonRows(M);
}

}  // namespace uvs
