// Files in tests: a whole file as a string, and a fresh temporary folder.
#pragma once

#include <stdlib.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace uvs {

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A new folder /tmp/<prefix>XXXXXX (the test fails, and "/tmp" is returned, if it cannot be made).
inline std::string TempDir(const std::string& prefix) {
  std::string tmpl = "/tmp/" + prefix + "XXXXXX";
  const char* d = mkdtemp(tmpl.data());
  EXPECT_NE(d, nullptr) << tmpl;
  return d ? d : "/tmp";
}

/// A new file /tmp/<prefix>XXXXXX holding text; its path.
inline std::string WriteTempFile(const std::string& prefix, const std::string& text) {
  std::string name = "/tmp/" + prefix + "XXXXXX";
  const int fd = mkstemp(name.data());
  EXPECT_GE(fd, 0) << name;
  if (fd >= 0) close(fd);
  std::ofstream(name, std::ios::binary) << text;  // as given, NUL bytes too
  return name;
}

}  // namespace uvs
