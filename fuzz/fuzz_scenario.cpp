// Fuzz target: scenario TOML text -> validated Scenario (io/scenario_io.hpp ParseScenario),
// for both what simulate needs and what identify needs. A scenario that parses must also
// survive the trip uvs itself makes (simulate writes scenario.toml, verify --trajectory and
// report read it back): ScenarioToToml -> ParseScenario succeeds and ScenarioToToml is then a
// fixed point (but for comments). A failed trip is a finding (abort), not an expected error.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz/fuzz_util.hpp"
#include "io/errors.hpp"
#include "io/scenario_io.hpp"

namespace {

// The text without its comment lines (the first writing notes "expanded from preset ...").
std::string WithoutComments(const std::string& toml) {
  std::string out, line;
  for (std::size_t a = 0; a < toml.size();) {
    std::size_t b = toml.find('\n', a);
    if (b == std::string::npos) b = toml.size();
    line = toml.substr(a, b - a);
    if (line.find_first_not_of(' ') == std::string::npos || line[line.find_first_not_of(' ')] != '#') out += line + "\n";
    a = b + 1;
  }
  return out;
}

void Check(const std::string& text, uvs::ScenarioNeeds needs) {
  uvs::Scenario s;
  try {
    s = uvs::ParseScenario(text, "fuzz.toml", {}, needs);
  } catch (const uvs::InputError&) {
    return;  // the expected answer to bad input
  }
  const std::string once = uvs::ScenarioToToml(s);
  std::string twice;
  try {
    twice = uvs::ScenarioToToml(uvs::ParseScenario(once, "written.toml", {}, needs));
  } catch (const uvs::InputError& e) {
    std::fprintf(stderr, "fuzz_scenario: the written scenario does not read back: %s\n--- written:\n%s\n", e.what(),
                 once.c_str());
    std::abort();
  }
  if (WithoutComments(twice) != WithoutComments(once)) {
    std::fprintf(stderr, "fuzz_scenario: written, read, written again differs\n--- once:\n%s\n--- twice:\n%s\n",
                 once.c_str(), twice.c_str());
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > uvs::fuzz::kMaxInput) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Check(text, uvs::ScenarioNeeds::kFull);
  Check(text, uvs::ScenarioNeeds::kRobotFeatures);
  return 0;
}
