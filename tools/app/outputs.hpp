/// The files a command writes, kept apart from the files it reads, and written so that a failed
/// run never destroys what was there before.
///
/// Every path is resolved (the real path of its folder, symlinks followed, plus its name; an
/// existing file is also compared by device and inode, so hard links count as the same file).
/// check() refuses, with a usage error naming both, an output that equals another output or
/// any input, or that lies inside an input folder (a TUM folder's rgb/ or depth/).
///
/// A regular (or not yet existing) output is written to "NAME.partial" in the same folder and
/// renamed onto NAME by commit(); discard() (and the destructor, when commit() was never called)
/// removes the partial files only, so a file that existed before stays as it was. An output that
/// exists and is not a regular file (/dev/null, /dev/full, a FIFO, a terminal) is written in place.
/// commit() is thread-safe and idempotent (a signal-watching thread may call it before _Exit).
#pragma once

#include <mutex>
#include <string>
#include <vector>

namespace rgbdvo {

class OutputFiles {
 public:
  OutputFiles() = default;
  ~OutputFiles();
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;

  /// A file (or folder) the command reads. `what` names it in messages ("--gt", "the TUM list").
  /// Missing paths are ignored. `folder_of_inputs`: outputs inside it are refused too.
  void addInput(const std::string& what, const std::string& path, bool folder_of_inputs = false);
  /// An output. `in_place`: written under its own name whatever it is (a log appended to).
  void addOutput(const std::string& what, const std::string& path, bool in_place = false);
  /// Throws cli::UsageError "--stats 'a' and --trajectory 'a' are the same file" for the first
  /// clash found.
  void check() const;
  /// Where the output `path` (as given to addOutput) is to be opened for writing.
  std::string writePath(const std::string& path) const;
  /// Renames every partial file onto its output. Throws std::runtime_error naming the first
  /// rename that failed (the others are still tried).
  void commit();
  /// Removes the partial files; the outputs are left as they were.
  void discard();

  /// The resolved form of `path` compared by check() (exposed for tests).
  static std::string resolve(const std::string& path);

 private:
  struct Entry {
    std::string what, path, resolved, temp;  // temp empty: written in place
    bool folder = false;
    bool has_id = false;
    unsigned long long dev = 0, ino = 0;
  };
  static Entry make(const std::string& what, const std::string& path);
  std::vector<Entry> inputs_, outputs_;
  std::mutex mu_;
  bool done_ = false;
};

}  // namespace rgbdvo
