// Fuzz target: the JSON files of an output folder as report reads them. The bytes are written
// as summary.json, verify.json, identification.json and tune.json of one folder (each seed is
// one real file of its kind; the others then read the same text), and MakeReport builds the
// page (no figures: there is no trajectory). InputError is the expected answer.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.hpp"
#include "io/errors.hpp"
#include "reports/report.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > uvs::fuzz::kMaxInput) return 0;
  static const std::string dir = [] {
    const std::string d = uvs::fuzz::TempDir() + "/run";
    std::filesystem::create_directory(d);
    return d;
  }();
  for (const char* name : {"summary.json", "verify.json", "identification.json", "tune.json"})
    uvs::fuzz::WriteInput(std::string("run/") + name, data, size);
  uvs::fuzz::ReportOf(dir);
  return 0;
}
