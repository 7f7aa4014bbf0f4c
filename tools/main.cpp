// rgbdvo: the one executable. Subcommands live in tools/cmd_*.cpp and register themselves.
#include "config/config.hpp"
#include "core/text.hpp"
#include "tools/app/cli.hpp"

#include <exception>
#include <iostream>

using namespace rgbdvo;

static void usage(std::ostream& os) {
  os << "usage: rgbdvo <command> [options]   (rgbdvo <command> --help for details)\n\ncommands:\n";
  for (const auto& [name, info] : cli::commands()) os << "  " << name << std::string(10 - std::min<size_t>(9, name.size()), ' ') << info.summary << "\n";
}

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(std::cerr);
    return 2;
  }
  const std::string name = argv[1];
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
    return it->second.run(args);
  } catch (const cli::UsageError& e) {
    std::cerr << "rgbdvo " << name << ": " << escapeForMessage(e.what(), 1000) << "\n";
    return 2;
  } catch (const ConfigError& e) {  // a settings file the user gave: a usage error too
    std::cerr << "rgbdvo " << name << ": " << escapeForMessage(e.what(), 1000) << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "rgbdvo " << name << ": error: " << escapeForMessage(e.what(), 1000) << "\n";
    return 1;
  }
}
