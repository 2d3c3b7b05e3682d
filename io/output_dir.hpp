// An output folder that appears whole or not at all: files are written into a hidden sibling
// folder, which Commit() renames to the target (replacing an older one).
#pragma once

#include <string>

namespace uvs {

class OutputDir {
 public:
  /// Creates the staging folder next to `target`. Throws std::runtime_error when it cannot.
  explicit OutputDir(std::string target);
  /// Removes the staging folder unless committed.
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  /// Path of a file inside the staging folder.
  std::string Path(const std::string& name) const;
  void Write(const std::string& name, const std::string& contents) const;
  /// Moves the staging folder to the target.
  void Commit();

 private:
  std::string target_, staging_;
  bool committed_ = false;
};

}  // namespace uvs
