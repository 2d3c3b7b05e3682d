// Input errors: every message names the file, the line, the key, what was expected and what
// was found, on one line (shared/spec/files.md).
#pragma once

#include <stdexcept>
#include <string>

namespace uvs {

/// A value as an error message shows it: on one line, at most `max` characters (a longer one
/// is cut and ends in "…"), so a 5 000-character value does not flood the terminal.
inline std::string ShortenForMessage(std::string s, std::size_t max = 80) {
  for (char& c : s)
    if (c == '\n' || c == '\r' || c == '\0') c = ' ';
  if (s.size() > max) {
    std::size_t cut = max - 1;
    while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // not inside a UTF-8 sequence
    s = s.substr(0, cut) + "\xE2\x80\xA6";
  }
  return s;
}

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
    if (!found.empty()) s += ", found " + ShortenForMessage(found);
    return s;
  }

 private:
  std::string file_;
  int line_;
  std::string key_, expected_, found_;
};

}  // namespace uvs
