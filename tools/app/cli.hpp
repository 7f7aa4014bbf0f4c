/// Minimal argument parsing shared by the `rgbdvo` subcommands, and the command registry.
///
/// Exit codes: 0 success, 2 usage error (UsageError), 1 runtime error (any other exception).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace rgbdvo::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Parses "--key value", "--key=value" and "--flag". Options not declared raise UsageError.
class Args {
 public:
  /// `flags` take no value; `options` take one; `repeatable` may appear several times.
  Args(const std::vector<std::string>& argv, const std::vector<std::string>& flags,
       const std::vector<std::string>& options, const std::vector<std::string>& repeatable = {});
  bool flag(const std::string& name) const;
  bool has(const std::string& name) const;
  std::string get(const std::string& name, const std::string& def = "") const;
  std::string require(const std::string& name) const;  ///< UsageError when absent
  std::vector<std::string> all(const std::string& name) const;
  double getDouble(const std::string& name, double def) const;  ///< UsageError when not a number
  /// UsageError when not a decimal integer (no fraction, exponent or hex) or out of range of
  /// long long; the second form also when outside [lo, hi].
  long long getInt(const std::string& name, long long def) const;
  long long getInt(const std::string& name, long long def, long long lo, long long hi) const;
  /// A decimal integer in [0, 2^64 - 1] (seeds).
  uint64_t getUnsigned64(const std::string& name, uint64_t def) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> flags_set_;
  std::vector<std::string> positional_;
};

/// A subcommand: gets argv after the subcommand name, returns the exit code.
using Command = std::function<int(const std::vector<std::string>& args)>;

struct CommandInfo {
  std::string name;
  std::string summary;
  Command run;
};

/// Registers a subcommand (call from a static initialiser in tools/cmd_NAME.cpp).
bool registerCommand(const std::string& name, const std::string& summary, Command run);
const std::map<std::string, CommandInfo>& commands();

/// True when `args` asks for help (-h or --help anywhere).
bool wantsHelp(const std::vector<std::string>& args);

/// True when stderr is a terminal (progress lines are shown only then, unless forced).
bool stderrIsTty();

}  // namespace rgbdvo::cli
