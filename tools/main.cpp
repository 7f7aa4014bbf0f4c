// rgbdvo: the one executable. Subcommands live in tools/cmd_*.cpp and register themselves.
#include "config/config.hpp"
#include "core/text.hpp"
#include "rgbdvo/version.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/log.hpp"
#include "tools/app/runtime.hpp"

#include <csignal>
#include <cstring>

#include <exception>
#include <iostream>

using namespace rgbdvo;

static void usage(std::ostream& os) {
  os << "usage: rgbdvo <command> [options]   (rgbdvo <command> --help for details)\n"
        "       rgbdvo --version\n\n"
        "every command also takes --log-level debug|info|warning|error|off (default info) and\n"
        "--log-file FILE (append the timestamped log lines there too)\n\ncommands:\n";
  for (const auto& [name, info] : cli::commands()) os << "  " << name << std::string(10 - std::min<size_t>(9, name.size()), ' ') << info.summary << "\n";
}

// Before any library initializer runs (the executable's .preinit_array): SIGPIPE is ignored, so a
// closed stdout/stderr pipe turns into failed writes (dropped and counted, log::console) instead
// of killing the odometry; the commands that stop cleanly on SIGINT/SIGTERM/SIGHUP catch them
// from here on, so a signal during start-up still gives a clean stop and exit 0.
static void earlyInit(int argc, char** argv, char**) {
  std::signal(SIGPIPE, SIG_IGN);
  if (argc >= 2 && (std::strcmp(argv[1], "run") == 0 || std::strcmp(argv[1], "listen") == 0))
    rgbdvo::captureStopSignalsEarly();
}
__attribute__((section(".preinit_array"), used)) static void (*const kEarlyInit)(int, char**, char**) = earlyInit;

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(std::cerr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--version" || name == "version") {
    std::cout << "rgbdvo " << kVersion << "\n";
    return 0;
  }
  if (name == "--help" || name == "-h" || name == "help") {
    usage(std::cout);
    return 0;
  }
  auto it = cli::commands().find(name);
  if (it == cli::commands().end()) {
    std::cerr << "rgbdvo: unknown command '" << name << "'\n";
    usage(std::cerr);
    return 2;
  }
  std::vector<std::string> args(argv + 2, argv + argc);
  try {
    // --log-level / --log-file belong to every command: taken out here, before its own parsing.
    std::vector<std::string> rest;
    for (size_t i = 0; i < args.size(); ++i) {
      std::string key = args[i], value;
      bool inline_value = false;
      if (const size_t eq = key.find('='); key.rfind("--log-", 0) == 0 && eq != std::string::npos) {
        value = key.substr(eq + 1);
        key = key.substr(0, eq);
        inline_value = true;
      }
      if (key != "--log-level" && key != "--log-file") {
        rest.push_back(args[i]);
        continue;
      }
      if (!inline_value) {
        if (i + 1 >= args.size()) throw cli::UsageError(key + " needs a value");
        value = args[++i];
      }
      if (key == "--log-level") {
        log::Level l;
        if (!log::parseLevel(value, l))
          throw cli::UsageError("--log-level = '" + value + "': expected debug, info, warning, error or off");
        log::setLevel(l);
      } else {
        if (value.empty()) throw cli::UsageError("--log-file = '': expected a file path");
        log::setFile(value);
      }
    }
    log::debug("rgbdvo " + std::string(kVersion) + " " + name);
    const int rc = it->second.run(rest);
    // A log file that could not be written (full disk, /dev/full) is a failed output.
    if (const std::string e = log::fileError(); !e.empty()) {
      log::console(std::cerr, "rgbdvo " + name + ": error: " + escapeForMessage(e, 1000) + "\n");
      return rc == 0 ? 1 : rc;
    }
    return rc;
  } catch (const cli::UsageError& e) {
    const std::string msg = escapeForMessage(e.what(), 1000);
    log::console(std::cerr, "rgbdvo " + name + ": " + msg + "\n");
    log::fileOnly(log::Level::kError, "rgbdvo " + name + ": " + msg);
    return 2;
  } catch (const ConfigError& e) {  // a settings file the user gave: a usage error too
    const std::string msg = escapeForMessage(e.what(), 1000);
    log::console(std::cerr, "rgbdvo " + name + ": " + msg + "\n");
    log::fileOnly(log::Level::kError, "rgbdvo " + name + ": " + msg);
    return 2;
  } catch (const std::exception& e) {
    const std::string msg = escapeForMessage(e.what(), 1000);
    log::console(std::cerr, "rgbdvo " + name + ": error: " + msg + "\n");
    log::fileOnly(log::Level::kError, "rgbdvo " + name + ": error: " + msg);
    return 1;
  }
}
