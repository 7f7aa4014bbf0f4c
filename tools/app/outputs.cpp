#include "tools/app/outputs.hpp"

#include "core/text.hpp"
#include "tools/app/cli.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace fs = std::filesystem;

namespace rgbdvo {

std::string OutputFiles::resolve(const std::string& path) {
  std::error_code ec;
  fs::path abs = fs::absolute(fs::path(path), ec);
  if (ec) abs = fs::path(path);
  abs = abs.lexically_normal();
  if (abs.has_filename()) {
    // The folder's real path plus the name; an existing symlink is followed to its target.
    fs::path dir = fs::weakly_canonical(abs.parent_path(), ec);
    if (ec) dir = abs.parent_path();
    fs::path full = dir / abs.filename();
    if (fs::is_symlink(full, ec)) {
      const fs::path target = fs::weakly_canonical(full, ec);
      if (!ec) full = target;
    }
    return full.string();
  }
  const fs::path dir = fs::weakly_canonical(abs, ec);  // "DIR/": a folder
  return (ec ? abs : dir).string();
}

OutputFiles::Entry OutputFiles::make(const std::string& what, const std::string& path) {
  Entry e;
  e.what = what;
  e.path = path;
  e.resolved = resolve(path);
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    e.has_id = true;
    e.dev = static_cast<unsigned long long>(st.st_dev);
    e.ino = static_cast<unsigned long long>(st.st_ino);
  }
  return e;
}

OutputFiles::~OutputFiles() { discard(); }

void OutputFiles::addInput(const std::string& what, const std::string& path, bool folder_of_inputs) {
  if (path.empty()) return;
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  Entry e = make(what, path);
  e.folder = folder_of_inputs;
  inputs_.push_back(std::move(e));
}

void OutputFiles::addOutput(const std::string& what, const std::string& path, bool in_place) {
  Entry e = make(what, path);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  const bool regular_or_missing = !fs::exists(st) || fs::is_regular_file(st);
  if (!in_place && regular_or_missing && !path.empty() && fs::path(path).has_filename()) e.temp = path + ".partial";
  outputs_.push_back(std::move(e));
}

namespace {
bool same(const std::string& a_res, bool a_id, unsigned long long a_dev, unsigned long long a_ino, const std::string& b_res,
          bool b_id, unsigned long long b_dev, unsigned long long b_ino) {
  if (a_res == b_res) return true;
  return a_id && b_id && a_dev == b_dev && a_ino == b_ino;
}
bool inside(const std::string& file, const std::string& folder) {
  const fs::path f(file), d(folder);
  auto fi = f.begin();
  for (auto di = d.begin(); di != d.end(); ++di, ++fi) {
    if (di->empty()) continue;  // a trailing separator
    if (fi == f.end() || *fi != *di) return false;
  }
  return fi != f.end();
}
std::string quoted(const std::string& p) { return "'" + escapeForMessage(p, 300) + "'"; }
}  // namespace

void OutputFiles::check() const {
  for (size_t i = 0; i < outputs_.size(); ++i) {
    const Entry& o = outputs_[i];
    // A device written in place (/dev/null for two outputs) is no clash: nothing is kept there.
    const bool device = o.temp.empty() && o.has_id && !fs::is_regular_file(o.path);
    for (size_t j = 0; j < i && !device; ++j) {
      const Entry& p = outputs_[j];
      if (same(o.resolved, o.has_id, o.dev, o.ino, p.resolved, p.has_id, p.dev, p.ino))
        throw cli::UsageError(o.what + " " + quoted(o.path) + " and " + p.what + " " + quoted(p.path) +
                              " are the same file: give each output its own path");
    }
    for (const Entry& in : inputs_) {
      if (same(o.resolved, o.has_id, o.dev, o.ino, in.resolved, in.has_id, in.dev, in.ino))
        throw cli::UsageError(o.what + " " + quoted(o.path) + " is an input of this run (" + in.what + " " +
                              quoted(in.path) + "): refusing to overwrite it");
      if (in.folder && inside(o.resolved, in.resolved))
        throw cli::UsageError(o.what + " " + quoted(o.path) + " is inside an input folder (" + in.what + " " +
                              quoted(in.path) + "): refusing to write there");
    }
  }
}

std::string OutputFiles::writePath(const std::string& path) const {
  for (const Entry& o : outputs_)
    if (o.path == path) return o.temp.empty() ? o.path : o.temp;
  return path;
}

void OutputFiles::commit() {
  std::lock_guard<std::mutex> lk(mu_);
  if (done_) return;
  done_ = true;
  std::string first_error;
  for (const Entry& o : outputs_) {
    if (o.temp.empty()) continue;
    std::error_code ec;
    if (!fs::exists(o.temp, ec)) continue;  // never opened (the run stopped before)
    if (std::rename(o.temp.c_str(), o.path.c_str()) != 0 && first_error.empty())
      first_error = o.what + " " + quoted(o.path) + ": cannot rename " + quoted(o.temp) + " into place: " + std::strerror(errno);
  }
  if (!first_error.empty()) throw std::runtime_error(first_error);
}

void OutputFiles::discard() {
  std::lock_guard<std::mutex> lk(mu_);
  if (done_) return;
  done_ = true;
  for (const Entry& o : outputs_) {
    if (o.temp.empty()) continue;
    std::error_code ec;
    if (fs::is_regular_file(o.temp, ec)) fs::remove(o.temp, ec);
  }
}

}  // namespace rgbdvo
