// Files of `uvs tune`: evaluations.csv (appended as each evaluation finishes, read back by
// --resume), tune.json and tuned.toml.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/scenario.hpp"
#include "tune/tune.hpp"

namespace uvs {

/// Appends one evaluation to DIR/evaluations.csv (writing the header first when new).
class EvaluationLog {
 public:
  EvaluationLog(const std::string& path, const std::vector<std::string>& variables, int runs);
  void Append(const TuneEvaluation& e);

 private:
  std::string path_;
  std::vector<std::string> variables_;
  int runs_;
};

/// The rows of an evaluations.csv as TuneOptions::replay wants them (InputError when malformed).
std::vector<std::vector<double>> ReadEvaluations(const std::string& path, int variables);

nlohmann::json TuneJson(const TuneResult& r, const std::vector<Scenario>& scenarios, const TuneOptions& o);

}  // namespace uvs
