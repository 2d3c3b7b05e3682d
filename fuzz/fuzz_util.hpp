// Shared by the fuzz targets: a per-process temporary folder (the readers take paths), and the
// one rule of every target: an InputError (or another std::exception a reader documents) is the
// expected answer to bad bytes; only a crash, a sanitizer report or a hang is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "io/errors.hpp"
#include "reports/report.hpp"

namespace uvs::fuzz {

/// $TMPDIR/uvs-fuzz-PID-XXXXXX, made on first use and removed when the process exits normally
/// (a crashing input leaves it behind, with the input in it: useful, not harmful).
inline const std::string& TempDir() {
  // Never destroyed: the exit handler that removes the folder runs after static destructors.
  static const std::string* dir = [] {
    const char* base = std::getenv("TMPDIR");
    auto* d = new std::string(std::string(base && *base ? base : "/tmp") + "/uvs-fuzz-" + std::to_string(getpid()) +
                              "-XXXXXX");
    if (!mkdtemp(d->data())) std::abort();  // nowhere to put the input: nothing can be tested
    std::atexit([] { std::error_code ec; std::filesystem::remove_all(TempDir(), ec); });
    return d;
  }();
  return *dir;
}

/// Writes the fuzzer's bytes to TempDir()/name (truncating) and returns the path.
inline std::string WriteInput(const std::string& name, const uint8_t* data, std::size_t size) {
  const std::string path = TempDir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) std::abort();
  return path;
}

/// Inputs longer than this are skipped: the readers are linear in the size, and libFuzzer's
/// -max_len already bounds what it makes; this only guards a replayed file.
constexpr std::size_t kMaxInput = 1 << 20;

/// The report of the folder `dir` as `uvs report` makes it, without gnuplot: every reader
/// the report uses, on whatever the target wrote there.
inline void ReportOf(const std::string& dir) {
  try {
    uvs::ReportOptions ro;
    ro.render = false;
    uvs::ReportSummary summary;
    uvs::MakeReport(ro, {dir}, TempDir() + "/report", &summary);
  } catch (const uvs::InputError&) {
  }
}

}  // namespace uvs::fuzz
