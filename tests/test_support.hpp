/// Helpers shared by the tests: where the real data is, and a clean skip when it is absent.
#pragma once

#include <catch2/catch.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace rgbdvo::test {

/// Root of the shared real data: $RGBDVO_DATA, else ../shared/data beside the source tree.
inline std::string dataRoot() {
  if (const char* e = std::getenv("RGBDVO_DATA"); e && *e) return e;
  return RGBDVO_DEFAULT_DATA;
}

/// Path of a data folder/file, or "" when the data is absent (the caller then skips).
inline std::string dataPath(const std::string& rel) {
  std::filesystem::path p = std::filesystem::path(dataRoot()) / rel;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

inline std::string binPath(const std::string& name) { return std::string(RGBDVO_BIN_DIR) + "/" + name; }

/// A fresh empty temporary directory for one test.
inline std::filesystem::path tempDir(const std::string& tag) {
  auto p = std::filesystem::temp_directory_path() / ("rgbdvo_test_" + tag + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// A shell command's exit status (-1: it did not exit normally or did not start) and what it
/// printed on stdout (and stderr, where the command line redirects it there).
struct Cmd {
  int rc = -1;
  std::string out;
};

/// Runs `cmd_line` through popen (sh -c) and collects its stdout.
inline Cmd runCaptured(const std::string& cmd_line) {
  Cmd c;
  FILE* p = popen(cmd_line.c_str(), "r");
  if (!p) return c;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) c.out.append(buf, n);
  const int st = pclose(p);
  c.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return c;
}

/// A file's bytes ("" when it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace rgbdvo::test

/// Skips the rest of a test case when shared data is missing (Catch2 v2 has no SKIP).
#define RGBDVO_REQUIRE_DATA(var, rel)                                   \
  const std::string var = rgbdvo::test::dataPath(rel);                  \
  if (var.empty()) {                                                    \
    WARN("skipped: " << rel << " not found under " << rgbdvo::test::dataRoot()); \
    return;                                                             \
  }
