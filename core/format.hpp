// Numbers in messages: one formatting helper for every module.
#pragma once

#include <cstdio>
#include <string>

namespace uvs {

/// v with `digits` significant digits (%g): for reasons, notes and reports, not for data files.
inline std::string FormatSig(double v, int digits = 6) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace uvs
