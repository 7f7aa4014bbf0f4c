#include "core/text.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <sys/stat.h>
#include <unistd.h>

namespace rgbdvo {

std::string regularFileProblem(const std::string& path) {
  if (path.empty()) return "empty path";
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int e = errno;
    if (e == ENOENT) return "no such file";
    if (e == ELOOP) return "symlink loop (too many levels of symbolic links)";
    return std::strerror(e);
  }
  if (S_ISDIR(st.st_mode)) return "is a directory, expected a file";
  if (!S_ISREG(st.st_mode)) return "is not a regular file (FIFO, device or socket), expected a file";
  return {};
}

LineRead readLineBounded(std::istream& in, std::string& line, size_t max_bytes) {
  line.clear();
  std::streambuf* sb = in.rdbuf();
  if (!sb || !in.good()) return in.bad() ? LineRead::kError : LineRead::kEof;
  for (;;) {
    int c;
    try {
      c = sb->sbumpc();
    } catch (...) {
      in.setstate(std::ios::badbit);
      return LineRead::kError;
    }
    if (c == std::char_traits<char>::eof()) {
      in.setstate(std::ios::eofbit);
      return line.empty() ? LineRead::kEof : LineRead::kLine;
    }
    if (c == '\n') return LineRead::kLine;
    if (line.size() >= max_bytes) return LineRead::kTooLong;
    line.push_back(static_cast<char>(c));
  }
}

namespace {
// Length of the valid UTF-8 sequence starting at s[i] (2..4), or 0.
size_t utf8Length(const std::string& s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  size_t n = 0;
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c >= 0xE0 && c <= 0xEF) n = 3;
  else if (c >= 0xF0 && c <= 0xF4) n = 4;
  else return 0;
  if (i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k)
    if ((b(i + k) & 0xC0) != 0x80) return 0;
  // Overlong forms, surrogates and code points above U+10FFFF.
  if (c == 0xE0 && b(i + 1) < 0xA0) return 0;
  if (c == 0xED && b(i + 1) >= 0xA0) return 0;
  if (c == 0xF0 && b(i + 1) < 0x90) return 0;
  if (c == 0xF4 && b(i + 1) >= 0x90) return 0;
  return n;
}
}  // namespace

std::string escapeForMessage(const std::string& s, size_t max_bytes) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(std::min(s.size(), max_bytes) + 16);
  size_t i = 0;
  while (i < s.size()) {
    if (out.size() >= max_bytes) {
      out += "...(" + std::to_string(s.size() - i) + " more bytes)";
      break;
    }
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7F) {
      out.push_back(static_cast<char>(c));
      ++i;
    } else if (c == '\n') {
      out += "\\n", ++i;
    } else if (c == '\r') {
      out += "\\r", ++i;
    } else if (c == '\t') {
      out += "\\t", ++i;
    } else if (const size_t n = c >= 0x80 ? utf8Length(s, i) : 0; n > 0) {
      out.append(s, i, n);
      i += n;
    } else {
      out += "\\x";
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
      ++i;
    }
  }
  return out;
}

// --------------------------------------------------------------------------- CheckedLineWriter

CheckedLineWriter::CheckedLineWriter(const std::string& path, const std::string& what, const std::string& write_to)
    : path_(path), what_(what), file_(write_to.empty() ? path : write_to) {
  f_ = std::fopen(file_.c_str(), "w");
  if (!f_) throw OpenForWritingError(what_ + " '" + path_ + "': cannot open for writing: " + std::strerror(errno));
}

CheckedLineWriter::~CheckedLineWriter() {
  if (f_) std::fclose(f_);
}

void CheckedLineWriter::fail(const char* op, int err) {
  error_ = what_ + " '" + path_ + "': " + op + " failed: " + std::strerror(err ? err : EIO);
  if (f_) {
    // The buffer may hold part of a line; dropping it on close is fine: the file is cut to the
    // whole lines that reached it before.
    std::fclose(f_);
    f_ = nullptr;
    if (::truncate(file_.c_str(), static_cast<off_t>(bytes_)) != 0) {
      // /dev/full, a pipe: nothing to cut. The error thrown below is what matters.
    }
  }
  throw std::runtime_error(error_);
}

void CheckedLineWriter::writeLine(const std::string& line) {
  if (!f_) throw std::runtime_error(error_.empty() ? what_ + " '" + path_ + "': already closed" : error_);
  errno = 0;
  if (std::fwrite(line.data(), 1, line.size(), f_) != line.size() || std::fputc('\n', f_) == EOF ||
      std::fflush(f_) != 0)
    fail("write", errno);
  bytes_ += line.size() + 1;
  ++lines_;
}

void CheckedLineWriter::flush() {
  if (!f_) {
    if (!error_.empty()) throw std::runtime_error(error_);
    return;
  }
  errno = 0;
  if (std::fflush(f_) != 0) fail("flush", errno);
}

void CheckedLineWriter::close() {
  if (!f_) {
    if (!error_.empty()) throw std::runtime_error(error_);
    return;
  }
  errno = 0;
  std::FILE* f = f_;
  f_ = nullptr;
  const bool flushed = std::fflush(f) == 0;
  const int err = errno;
  if (std::fclose(f) != 0 || !flushed) {
    error_ = what_ + " '" + path_ + "': close failed: " + std::strerror(flushed ? (errno ? errno : EIO) : err);
    throw std::runtime_error(error_);
  }
}

}  // namespace rgbdvo
