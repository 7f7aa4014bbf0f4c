#include "tools/app/log.hpp"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <iostream>
#include <stdexcept>

namespace rgbdvo::log {

namespace {
std::atomic<int> g_level{static_cast<int>(Level::kInfo)};
std::mutex g_mu;
std::ostream* g_stream = &std::cerr;
std::FILE* g_file = nullptr;
std::string g_file_path;
std::atomic<unsigned long long> g_console_drops{0};
std::string g_file_error;  // the first failed write to the log file ("" = none)

// Caller holds g_mu. Writes and flushes; the first failure (disk full, /dev/full, EIO) is kept
// for fileError(), so that the command can report it and fail instead of logging into the void.
void fileWriteLocked(const std::string& text) {
  if (!g_file) return;
  errno = 0;
  const bool ok = std::fputs(text.c_str(), g_file) >= 0 && std::fflush(g_file) == 0;
  if (!ok) {
    if (g_file_error.empty())
      g_file_error = "log file '" + g_file_path + "': write failed: " + std::strerror(errno ? errno : EIO);
    std::clearerr(g_file);
  }
}

// Caller holds g_mu.
void fileLineLocked(Level l, const std::string& message) { fileWriteLocked(format(l, message)); }

// Caller holds g_mu.
bool consoleLocked(std::ostream& os, const std::string& text) {
  os << text << std::flush;
  if (os) return true;
  os.clear();
  if (g_console_drops.fetch_add(1) == 0)
    fileLineLocked(Level::kWarning, "a console write failed (closed pipe or terminal): console output is dropped and counted from here on");
  return false;
}

}  // namespace

std::string format(Level l, const std::string& message) { return timestamp() + " " + levelName(l) + ": " + message + "\n"; }

bool parseLevel(const std::string& t, Level& out) {
  if (t == "debug") out = Level::kDebug;
  else if (t == "info") out = Level::kInfo;
  else if (t == "warning" || t == "warn") out = Level::kWarning;
  else if (t == "error") out = Level::kError;
  else if (t == "off") out = Level::kOff;
  else return false;
  return true;
}

const char* levelName(Level l) {
  switch (l) {
    case Level::kDebug: return "debug";
    case Level::kInfo: return "info";
    case Level::kWarning: return "warning";
    case Level::kError: return "error";
    case Level::kOff: return "off";
  }
  return "?";
}

void setLevel(Level l) { g_level.store(static_cast<int>(l)); }
Level level() { return static_cast<Level>(g_level.load()); }

void setStream(std::ostream* os) {
  std::lock_guard<std::mutex> lk(g_mu);
  g_stream = os;
}

void setFile(const std::string& path) {
  std::lock_guard<std::mutex> lk(g_mu);
  if (g_file) std::fclose(g_file);
  g_file = nullptr;
  g_file_path.clear();
  g_file_error.clear();
  if (path.empty()) return;
  g_file = std::fopen(path.c_str(), "a");
  if (g_file) g_file_path = path;
  if (!g_file) throw std::runtime_error("log file '" + path + "': cannot open for appending: " + std::strerror(errno));
}

std::string fileError() {
  std::lock_guard<std::mutex> lk(g_mu);
  return g_file_error;
}

std::string filePath() {
  std::lock_guard<std::mutex> lk(g_mu);
  return g_file_path;
}

std::string timestamp() {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const std::time_t t = system_clock::to_time_t(now);
  const long ms = static_cast<long>(duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[64];
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03ldZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return b;
}

void write(Level l, const std::string& message) {
  if (!enabled(l)) return;
  const std::string s = format(l, message);
  std::lock_guard<std::mutex> lk(g_mu);
  if (g_stream) consoleLocked(*g_stream, s);
  fileWriteLocked(s);
}

void fileOnly(Level l, const std::string& message) {
  if (!enabled(l)) return;
  std::lock_guard<std::mutex> lk(g_mu);
  fileLineLocked(l, message);
}

bool console(std::ostream& os, const std::string& text) {
  std::lock_guard<std::mutex> lk(g_mu);
  return consoleLocked(os, text);
}

unsigned long long consoleDrops() { return g_console_drops.load(); }

}  // namespace rgbdvo::log
