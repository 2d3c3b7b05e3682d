#include "io/output_dir.hpp"

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>

#include <signal.h>
#include <unistd.h>

#include "io/errors.hpp"

#ifndef UVS_VERSION
#define UVS_VERSION "unknown"
#endif

namespace uvs {
namespace fs = std::filesystem;
namespace {

// Every name uvs writes at the top of an output folder (simulate, identify, verify, report,
// tune): a folder holding only these (and figures/ of report files) is an older uvs output.
const std::set<std::string>& UvsNames() {
  static const std::set<std::string> names{
      kOutputMarker,   "trajectory.csv", "history.csv",     "summary.json", "scenario.toml",
      "identification.json", "camera.yaml", "residuals.csv", "verify.json", "timeseries.csv",
      "index.html",    "summary.md",     "evaluations.csv", "tune.json",    "tuned.toml",
      "tune_options.json"};
  return names;
}

bool IsReportFigures(const fs::path& dir) {
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string ext = e.path().extension().string();
    if (!e.is_regular_file(ec) || (ext != ".dat" && ext != ".gp" && ext != ".svg")) return false;
  }
  return !ec;
}

// The pid in NAME<tag>PID[suffix], or 0 when `entry` is not such a name.
pid_t StagingPid(const std::string& entry, const std::string& prefix, const std::string& suffix) {
  if (entry.size() <= prefix.size() + suffix.size() || entry.compare(0, prefix.size(), prefix) != 0 ||
      entry.compare(entry.size() - suffix.size(), suffix.size(), suffix) != 0)
    return 0;
  const std::string digits = entry.substr(prefix.size(), entry.size() - prefix.size() - suffix.size());
  if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) return 0;
  return static_cast<pid_t>(std::atol(digits.c_str()));
}

bool ProcessIsGone(pid_t pid) { return pid != ::getpid() && ::kill(pid, 0) != 0 && errno == ESRCH; }

}  // namespace

std::string ResolveOutputPath(const std::string& target) {
  std::string t = target;
  while (t.size() > 1 && t.back() == '/') t.pop_back();
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(t, ec), ec);
  if (ec) p = fs::absolute(t).lexically_normal();
  std::string s = p.string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return s;
}

bool IsReplaceableOutput(const std::string& target, std::string* why) {
  auto no = [why](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(target, ec);
  if (!fs::exists(st)) return true;
  if (fs::is_symlink(st)) return no("a symbolic link");
  if (!fs::is_directory(st)) return no("a file that uvs did not write");
  if (fs::exists(fs::path(target) / kOutputMarker, ec)) return true;
  for (const fs::directory_entry& e : fs::directory_iterator(target, ec)) {
    const std::string name = e.path().filename().string();
    if (name == "figures" && e.is_directory(ec) && IsReportFigures(e.path())) continue;
    if (!UvsNames().count(name) || !e.is_regular_file(ec))
      return no("a folder that uvs did not write (it holds '" + name + "')");
  }
  if (ec) return no("a folder that cannot be read (" + ec.message() + ")");
  return true;
}

void CheckOutputTarget(const std::string& target, bool force, const std::string& flag) {
  if (force) return;
  std::string why;
  if (!IsReplaceableOutput(ResolveOutputPath(target), &why))
    throw InputError(flag + " " + target, 0, "",
                     "a new path, an empty folder or an output folder of uvs (or --force to replace it)", why);
}

std::string OutputMarker(const std::string& verb) {
  return "uvs " + verb + " " + UVS_VERSION + "\n";
}

void CleanStaleStaging(const std::string& resolved_target) {
  const fs::path t(resolved_target);
  const std::string name = t.filename().string();
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(t.parent_path(), ec)) {
    const std::string entry = e.path().filename().string();
    pid_t pid = StagingPid(entry, name + ".uvs-staging-", "");
    if (!pid) pid = StagingPid(entry, "." + name + ".tmp-", "");
    if (pid) {
      if (ProcessIsGone(pid)) fs::remove_all(e.path(), ec);
      continue;
    }
    pid = StagingPid(entry, name + ".uvs-old-", "");
    if (!pid) pid = StagingPid(entry, "." + name + ".tmp-", ".old");
    if (pid && ProcessIsGone(pid)) {
      std::error_code ec2;
      if (!fs::exists(fs::symlink_status(t, ec2))) fs::rename(e.path(), t, ec2);  // the last output, back
      else fs::remove_all(e.path(), ec2);
    }
  }
}

OutputDir::OutputDir(const std::string& target, const std::string& verb, bool force) : force_(force) {
  CheckOutputTarget(target, force);
  target_ = ResolveOutputPath(target);
  const fs::path t(target_);
  std::error_code ec;
  fs::create_directories(t.parent_path(), ec);
  CleanStaleStaging(target_);
  const std::string pid = std::to_string(::getpid());
  staging_ = target_ + ".uvs-staging-" + pid;
  old_ = target_ + ".uvs-old-" + pid;
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec))
    throw std::runtime_error("cannot create " + staging_ + ": " + ec.message());
  Write(kOutputMarker, OutputMarker(verb));
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

std::string OutputDir::Path(const std::string& name) const { return staging_ + "/" + name; }

void OutputDir::Write(const std::string& name, const std::string& contents) const {
  std::ofstream out(Path(name), std::ios::binary | std::ios::trunc);
  out << contents;
  out.flush();
  if (!out) throw std::runtime_error("cannot write " + Path(name));
}

void OutputDir::Commit() {
  // Checked again: the target may have changed while the command worked.
  CheckOutputTarget(target_, force_);
  std::error_code ec;
  const bool had = fs::exists(fs::symlink_status(target_, ec));
  if (had) {
    fs::rename(target_, old_, ec);
    if (ec) throw std::runtime_error("cannot replace " + target_ + ": " + ec.message());
  }
  fs::rename(staging_, target_, ec);
  if (ec) {
    std::error_code ec2;
    if (had) fs::rename(old_, target_, ec2);
    throw std::runtime_error("cannot create " + target_ + ": " + ec.message());
  }
  committed_ = true;
  if (had) fs::remove_all(old_, ec);
}

}  // namespace uvs
