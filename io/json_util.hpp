// Eigen vectors and matrices as JSON arrays (rows of arrays); non-finite values as null.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace uvs {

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

/// A gain matrix as a scenario file would say it: a number when it is c I, its diagonal when it
/// is diagonal, else its rows.
template <class Derived> nlohmann::json GainMatrixJson(const Eigen::MatrixBase<Derived>& M) {
  const Eigen::Index n = M.rows();
  if (n == 0) return nlohmann::json();
  double off_identity = 0, off_diagonal = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) {
      const double v = M(i, j);
      off_identity = std::max(off_identity, std::abs(v - (i == j ? double(M(0, 0)) : 0.0)));
      if (i != j) off_diagonal = std::max(off_diagonal, std::abs(v));
    }
  if (off_identity == 0.0) return JsonNumber(M(0, 0));
  if (off_diagonal == 0.0) return JsonArray(M.diagonal());
  return JsonRows(M);
}

}  // namespace uvs
