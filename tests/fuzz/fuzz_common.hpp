/// Shared by the libFuzzer harnesses: a private scratch folder, file writing, and the seed
/// writer hook (RGBDVO_FUZZ_WRITE_SEEDS=DIR makes a harness write its generated seed cases to DIR
/// and exit; tools/fuzz.sh adds cases taken from the shared data at run time).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>
#include <unistd.h>

namespace rgbdvo::fuzz {

/// A folder of this process's own under /dev/shm (or the temp dir), made once.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    auto d = base / ("rgbdvo_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void writeBytes(const std::filesystem::path& p, const void* data, size_t n) {
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) std::abort();
  if (n) std::fwrite(data, 1, n, f);
  std::fclose(f);
}

/// Called from LLVMFuzzerInitialize: when RGBDVO_FUZZ_WRITE_SEEDS is set, writes `seeds` there
/// (seed_0, seed_1, ...) and exits.
inline void maybeWriteSeeds(const std::vector<std::string>& seeds) {
  const char* out = std::getenv("RGBDVO_FUZZ_WRITE_SEEDS");
  if (!out || !*out) return;
  std::filesystem::create_directories(out);
  for (size_t i = 0; i < seeds.size(); ++i) {
    const auto p = std::filesystem::path(out) / ("gen_" + std::to_string(i));
    writeBytes(p, seeds[i].data(), seeds[i].size());
  }
  std::printf("wrote %zu generated seeds to %s\n", seeds.size(), out);
  std::exit(0);
}

}  // namespace rgbdvo::fuzz
