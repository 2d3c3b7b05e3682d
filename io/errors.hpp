// Input errors: every message names the file, the line, the key, what was expected and what
// was found, on one line (shared/spec/files.md).
#pragma once

#include <stdexcept>
#include <string>

namespace uvs {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string key, std::string expected, std::string found)
      : std::runtime_error(Format(file, line, key, expected, found)),
        file_(std::move(file)),
        line_(line),
        key_(std::move(key)),
        expected_(std::move(expected)),
        found_(std::move(found)) {}

  const std::string& file() const { return file_; }
  int line() const { return line_; }  ///< 0 when no line applies
  const std::string& key() const { return key_; }
  const std::string& expected() const { return expected_; }
  const std::string& found() const { return found_; }

  /// "FILE:LINE: key 'K': expected E, found F" (the line and key parts omitted when empty).
  static std::string Format(const std::string& file, int line, const std::string& key,
                            const std::string& expected, const std::string& found) {
    std::string s = file;
    if (line > 0) s += ":" + std::to_string(line);
    s += ": ";
    if (!key.empty()) s += "key '" + key + "': ";
    s += "expected " + expected;
    if (!found.empty()) s += ", found " + found;
    return s;
  }

 private:
  std::string file_;
  int line_;
  std::string key_, expected_, found_;
};

}  // namespace uvs
