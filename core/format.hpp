// Numbers in messages: one formatting helper for every module.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/Core>

namespace uvs {

/// v with `digits` significant digits (%g): for reasons, notes and reports, not for data files.
inline std::string FormatSig(double v, int digits = 6) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// How a gain matrix (Kp 2x2, Kv n x n) is best said: a number when it is c I, its diagonal
/// when it is diagonal, else its rows. One rule for messages (FormatGain) and JSON.
enum class GainShape { kScalar, kDiagonal, kFull };
template <class Derived> GainShape ShapeOf(const Eigen::MatrixBase<Derived>& M) {
  double off_identity = 0, off_diagonal = 0;
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) {
      const double v = M(i, j);
      off_identity = std::max(off_identity, std::abs(v - (i == j ? double(M(0, 0)) : 0.0)));
      if (i != j) off_diagonal = std::max(off_diagonal, std::abs(v));
    }
  if (off_identity == 0.0) return GainShape::kScalar;
  return off_diagonal == 0.0 ? GainShape::kDiagonal : GainShape::kFull;
}

/// "c", "[a, b, c]" or "[[a, b], [c, d]]" by ShapeOf, each number by FormatSig.
template <class Derived> std::string FormatGain(const Eigen::MatrixBase<Derived>& M, int digits = 6) {
  if (M.size() == 0) return "-";
  auto list = [&](auto&& v) {
    std::string s = "[";
    for (Eigen::Index j = 0; j < v.size(); ++j) s += (j ? ", " : "") + FormatSig(v(j), digits);
    return s + "]";
  };
  switch (ShapeOf(M)) {
    case GainShape::kScalar: return FormatSig(M(0, 0), digits);
    case GainShape::kDiagonal: return list(M.diagonal());
    case GainShape::kFull: break;
  }
  std::string s = "[";
  for (Eigen::Index i = 0; i < M.rows(); ++i) s += (i ? ", " : "") + list(M.row(i));
  return s + "]";
}

}  // namespace uvs
