/// Levelled, timestamped log lines for the runtime and the CLI:
///   2026-12-16T14:30:01.123Z warning: skipped bad frame: depth_3.png: corrupt PNG
/// to stderr, and with setFile() also appended to a file (line-buffered: every line is flushed,
/// so a crash or a power cut keeps what was logged). Thread-safe: one mutex around each line.
///
/// A thin equivalent of spdlog rather than spdlog itself: rgbdvo needs four levels, UTC
/// timestamps and one optional file, and its logging happens a few times per second at most;
/// spdlog would add libspdlog + libfmt to the build, the .deb and every downstream link.
#pragma once

#include <mutex>
#include <ostream>
#include <string>

namespace rgbdvo::log {

enum class Level { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

/// "debug", "info", "warning" (or "warn"), "error", "off". False for anything else.
bool parseLevel(const std::string& text, Level& out);
const char* levelName(Level l);

/// Lines below `l` are dropped (default: info).
void setLevel(Level l);
Level level();
inline bool enabled(Level l) { return l >= level() && l != Level::kOff; }

/// Where stderr-side lines go (default std::cerr; tests may point it elsewhere).
void setStream(std::ostream* os);

/// Also append every line to `path` (created if missing). Throws std::runtime_error naming the
/// path and the reason when it cannot be opened. An empty path closes the file.
void setFile(const std::string& path);

/// The path given to setFile ("" when none).
std::string filePath();

/// "2026-12-16T14:30:01.123Z" (UTC, milliseconds).
std::string timestamp();

/// "TIMESTAMP LEVEL: message\n".
std::string format(Level l, const std::string& message);

/// Writes "TIMESTAMP LEVEL: message" when `l` is enabled.
void write(Level l, const std::string& message);
inline void debug(const std::string& m) { write(Level::kDebug, m); }
inline void info(const std::string& m) { write(Level::kInfo, m); }
inline void warning(const std::string& m) { write(Level::kWarning, m); }
inline void error(const std::string& m) { write(Level::kError, m); }

/// Writes `text` to a console stream (std::cerr, std::cout) and flushes it. SIGPIPE is ignored
/// (main), so a closed pipe or terminal makes the write fail instead of killing the process: the
/// text is dropped and counted, the stream's error state cleared, and the first drop is noted in
/// the log file. Returns false when dropped.
bool console(std::ostream& os, const std::string& text);
/// Console writes dropped so far.
unsigned long long consoleDrops();

/// The first failed write to the log file: "log file 'PATH': write failed: <errno text>", or ""
/// (main() reports it and exits 1).
std::string fileError();

/// Writes the line only to the log file, if any (for lines already printed on a stream of
/// their own: main()'s one-line errors, LogSink's stream).
void fileOnly(Level l, const std::string& message);

}  // namespace rgbdvo::log
