#include "io/output_dir.hpp"

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <unistd.h>

namespace uvs {
namespace fs = std::filesystem;

OutputDir::OutputDir(std::string target) : target_(std::move(target)) {
  while (target_.size() > 1 && target_.back() == '/') target_.pop_back();
  const fs::path t(target_);
  const fs::path parent = t.has_parent_path() ? t.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(parent, ec);
  staging_ = (parent / ("." + t.filename().string() + ".tmp-" + std::to_string(::getpid()))).string();
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec))
    throw std::runtime_error("cannot create " + staging_ + ": " + ec.message());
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
  std::error_code ec;
  const std::string old = staging_ + ".old";
  const bool had = fs::exists(target_, ec);
  if (had) {
    fs::rename(target_, old, ec);
    if (ec) throw std::runtime_error("cannot replace " + target_ + ": " + ec.message());
  }
  fs::rename(staging_, target_, ec);
  if (ec) {
    if (had) fs::rename(old, target_);
    throw std::runtime_error("cannot create " + target_ + ": " + ec.message());
  }
  committed_ = true;
  if (had) fs::remove_all(old, ec);
}

}  // namespace uvs
