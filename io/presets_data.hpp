// The scenario presets of scenarios/*.toml, compiled into the library by CMake
// (cmake/EmbedPresets.cmake), so `--preset NAME` works from any directory.
#pragma once

#include <vector>

namespace uvs {

struct EmbeddedPreset {
  const char* name;  ///< file name without .toml
  const char* text;  ///< the file's contents
};

const std::vector<EmbeddedPreset>& EmbeddedPresets();

}  // namespace uvs
