// Writing outputs so that nothing is ever half-written: write to a temporary name in the
// same directory, then rename over the target (rename is atomic on POSIX file systems).
#pragma once

#include <string>

namespace uvs {

/// Writes `contents` to `path` atomically. Throws std::runtime_error (with the path and the
/// system's reason) when the directory is not writable.
void WriteFileAtomic(const std::string& path, const std::string& contents);

}  // namespace uvs
