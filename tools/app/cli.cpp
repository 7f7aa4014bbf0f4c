#include "tools/app/cli.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <unistd.h>

namespace rgbdvo::cli {

namespace {
bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}
}  // namespace

Args::Args(const std::vector<std::string>& argv, const std::vector<std::string>& flags,
           const std::vector<std::string>& options, const std::vector<std::string>& repeatable) {
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.rfind("--", 0) != 0 || a.size() == 2) {
      positional_.push_back(a);
      continue;
    }
    std::string key = a.substr(2), value;
    bool inline_value = false;
    if (auto eq = key.find('='); eq != std::string::npos) {
      value = key.substr(eq + 1);
      key = key.substr(0, eq);
      inline_value = true;
    }
    if (contains(flags, key)) {
      if (inline_value) throw UsageError("--" + key + " takes no value");
      flags_set_.push_back(key);
    } else if (contains(options, key) || contains(repeatable, key)) {
      if (!inline_value) {
        if (i + 1 >= argv.size()) throw UsageError("--" + key + " needs a value");
        value = argv[++i];
      }
      if (values_.count(key) && !contains(repeatable, key))
        throw UsageError("--" + key + " given twice");
      values_[key].push_back(value);
    } else {
      throw UsageError("unknown option --" + key + " (see --help)");
    }
  }
}

bool Args::flag(const std::string& name) const { return contains(flags_set_, name); }
bool Args::has(const std::string& name) const { return values_.count(name) > 0; }
std::string Args::get(const std::string& name, const std::string& def) const {
  auto it = values_.find(name);
  return it == values_.end() ? def : it->second.back();
}
std::string Args::require(const std::string& name) const {
  if (!has(name)) throw UsageError("missing required option --" + name + " (see --help)");
  return get(name);
}
std::vector<std::string> Args::all(const std::string& name) const {
  auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}
double Args::getDouble(const std::string& name, double def) const {
  if (!has(name)) return def;
  const std::string s = get(name);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v) || errno == ERANGE)
    throw UsageError("--" + name + " = '" + s + "': expected a finite number");
  return v;
}
long long Args::getInt(const std::string& name, long long def) const {
  if (!has(name)) return def;
  const std::string s = get(name);
  bool digits = !s.empty();
  for (size_t i = 0; i < s.size() && digits; ++i)
    digits = std::isdigit(static_cast<unsigned char>(s[i])) || (i == 0 && s[i] == '-' && s.size() > 1);
  if (!digits) throw UsageError("--" + name + " = '" + s + "': expected an integer");
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno == ERANGE) throw UsageError("--" + name + " = '" + s + "': out of range");
  return v;
}
long long Args::getInt(const std::string& name, long long def, long long lo, long long hi) const {
  const long long v = getInt(name, def);
  if (has(name) && (v < lo || v > hi))
    throw UsageError("--" + name + " = " + get(name) + ": expected an integer in [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
  return v;
}
uint64_t Args::getUnsigned64(const std::string& name, uint64_t def) const {
  if (!has(name)) return def;
  const std::string s = get(name);
  bool digits = !s.empty();
  for (char c : s) digits = digits && std::isdigit(static_cast<unsigned char>(c));
  errno = 0;
  const unsigned long long v = digits ? std::strtoull(s.c_str(), nullptr, 10) : 0;
  if (!digits || errno == ERANGE)
    throw UsageError("--" + name + " = '" + s + "': expected an integer in [0, 18446744073709551615]");
  return static_cast<uint64_t>(v);
}

static std::map<std::string, CommandInfo>& registry() {
  static std::map<std::string, CommandInfo> r;
  return r;
}
bool registerCommand(const std::string& name, const std::string& summary, Command run) {
  registry()[name] = CommandInfo{name, summary, std::move(run)};
  return true;
}
const std::map<std::string, CommandInfo>& commands() { return registry(); }

bool wantsHelp(const std::vector<std::string>& args) {
  return contains(args, "--help") || contains(args, "-h");
}

bool stderrIsTty() { return isatty(2) != 0; }

}  // namespace rgbdvo::cli
