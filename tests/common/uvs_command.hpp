// The CLI suites' one way to run the executable under test and keep what it printed.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <string>

#include "tests/common/files.hpp"

namespace uvs {

struct CommandResult {
  int code = -1;  ///< the exit code, -1 when killed by a signal
  std::string out, err;
};

/// The executable under test (UVS_EXE, from the build); UVS_TEST_EXE runs the CLI suites
/// against another build, e.g. the one before a fix, to see its tests fail.
inline std::string UvsExe() {
  const char* e = std::getenv("UVS_TEST_EXE");
  return e && *e ? e : UVS_EXE;
}

/// Runs `uvs ARGS` through the shell, `prefix` first (e.g. a ulimit).
inline CommandResult RunUvs(const std::string& args, const std::string& prefix = "") {
  static const std::string dir = TempDir("uvs_cmd_");
  const std::string out = dir + "/stdout", err = dir + "/stderr";
  const int status = std::system((prefix + UvsExe() + " " + args + " >" + out + " 2>" + err).c_str());
  CommandResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  return r;
}

}  // namespace uvs
