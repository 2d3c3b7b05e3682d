// An output folder that appears whole or not at all, and that never replaces what uvs did not
// write. Files are written into a staging folder beside the target, NAME.uvs-staging-PID
// (visible on purpose: a user who finds one knows what it is), which Commit() renames to the
// target; an older uvs output there is first moved to NAME.uvs-old-PID and removed after.
//
// What may be replaced (README "Output folders"): nothing, an empty folder, or a folder uvs
// wrote: it holds the marker file `.uvs-output` ("uvs VERB VERSION"), or (outputs of uvs before
// the marker) only names uvs writes. Anything else, a plain file included, is refused with an
// InputError (exit 2) unless `force`.
#pragma once

#include <string>

namespace uvs {

/// The marker file uvs writes in every output folder.
inline constexpr const char* kOutputMarker = ".uvs-output";

/// The target as it will be used: made absolute and normalized (weakly_canonical), so that
/// "out/../out" names the folder out itself; trailing slashes dropped.
std::string ResolveOutputPath(const std::string& target);

/// True when uvs may replace `target` without --force (see above).
bool IsReplaceableOutput(const std::string& target, std::string* why = nullptr);

/// Throws InputError naming `flag` and the path when `target` may not be replaced and !force.
/// Commands call it before their work, so a refusal costs nothing.
void CheckOutputTarget(const std::string& target, bool force, const std::string& flag = "-o");

/// The marker's contents for `verb` ("uvs simulate 0.1.0\n").
std::string OutputMarker(const std::string& verb);

/// Removes staging folders NAME.uvs-staging-PID of processes that no longer run, next to
/// `resolved_target`; a NAME.uvs-old-PID of a dead process is put back when the target is
/// missing (the process died between its two renames) and removed otherwise. The hidden
/// .NAME.tmp-PID[.old] folders of older uvs versions are treated alike.
void CleanStaleStaging(const std::string& resolved_target);

class OutputDir {
 public:
  /// Checks the target (CheckOutputTarget), cleans stale staging, creates the staging folder
  /// with the marker of `verb` in it. Throws InputError (refused target) or std::runtime_error.
  OutputDir(const std::string& target, const std::string& verb, bool force = false);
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
  std::string target_, staging_, old_;
  bool force_ = false, committed_ = false;
};

}  // namespace uvs
