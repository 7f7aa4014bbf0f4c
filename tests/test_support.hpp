/// Helpers shared by the tests: where the real data is, and a clean skip when it is absent.
#pragma once

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>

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

}  // namespace rgbdvo::test

/// Skips the rest of a test case when shared data is missing (Catch2 v2 has no SKIP).
#define RGBDVO_REQUIRE_DATA(var, rel)                                   \
  const std::string var = rgbdvo::test::dataPath(rel);                  \
  if (var.empty()) {                                                    \
    WARN("skipped: " << rel << " not found under " << rgbdvo::test::dataRoot()); \
    return;                                                             \
  }
