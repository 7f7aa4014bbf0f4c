/// Safe handling of text that comes from outside: bounded line reading, checks that a path is a
/// regular file before it is read, and quoting of untrusted bytes for one-line messages.
///
/// Every input file rgbdvo reads (lists, trajectories, YAML) goes through these, so that a FIFO,
/// /dev/zero, a directory or a binary file gives a clear error instead of an unbounded read, and
/// so that raw bytes from such a file never reach a terminal unescaped.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <istream>
#include <stdexcept>
#include <string>

namespace rgbdvo {

/// Longest line accepted from a text input file (TUM lists, trajectories): far above any real
/// line (~100 bytes), far below what would hurt memory.
constexpr size_t kMaxInputLineBytes = 64 * 1024;

/// Largest YAML file accepted (the shipped ones are < 2 KiB).
constexpr size_t kMaxYamlFileBytes = 4 * 1024 * 1024;

/// Empty when `path` names an existing regular file (symlinks followed), else the reason
/// ("no such file", "is a directory", "is not a regular file (FIFO, device or socket)",
/// "symlink loop", ...). Never throws.
std::string regularFileProblem(const std::string& path);

enum class LineRead { kLine, kEof, kTooLong, kError };

/// Reads one line (without its '\n') of at most `max_bytes` bytes. kTooLong: the line is longer
/// (the stream is left mid-line; stop reading); kError: the stream failed (read error).
LineRead readLineBounded(std::istream& in, std::string& line, size_t max_bytes = kMaxInputLineBytes);

/// `s` made safe for a one-line message: control bytes, DEL and bytes that are not part of valid
/// UTF-8 become \xNN (\n, \r, \t as \n \r \t), and the result is cut at about `max_bytes` with
/// "...(N more bytes)".
std::string escapeForMessage(const std::string& s, size_t max_bytes = 200);

/// A file that cannot be opened for writing (missing folder, permissions): thrown before anything
/// was written, so a caller can treat it as a usage error.
struct OpenForWritingError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A text file written line by line, each line flushed, every write checked. The first failed
/// write (disk full, I/O error) throws std::runtime_error "WHAT 'PATH': write failed: <errno
/// text>", cuts a torn last line off a regular file (so the file holds linesWritten() whole
/// lines; /dev/full or a pipe cannot be cut) and closes the file; later calls throw the same
/// error. `what` names the file in messages ("trajectory", "stats file", ...).
class CheckedLineWriter {
 public:
  /// `write_to`, when not empty, is the file actually written (a temporary name of `path`);
  /// messages still name `path`.
  CheckedLineWriter(const std::string& path, const std::string& what, const std::string& write_to = "");  ///< throws OpenForWritingError naming errno
  ~CheckedLineWriter();
  CheckedLineWriter(const CheckedLineWriter&) = delete;
  CheckedLineWriter& operator=(const CheckedLineWriter&) = delete;
  /// Writes `line` and a newline, then flushes.
  void writeLine(const std::string& line);
  /// Throws when an earlier write failed or fflush fails now.
  void flush();
  /// Flushes and closes (fclose checked). Throws like flush(). Idempotent.
  void close();
  uint64_t linesWritten() const { return lines_; }
  const std::string& path() const { return path_; }

 private:
  [[noreturn]] void fail(const char* op, int err);
  std::FILE* f_ = nullptr;
  std::string path_, what_, error_, file_;
  uint64_t bytes_ = 0, lines_ = 0;
};

}  // namespace rgbdvo
