// The `raillomer` command line: `raillomer <command> [options]`; `raillomer help` lists them.
#include <cstdio>
#include <cstring>
#include <vector>

#include "commands.h"

namespace raillomer::cli {
namespace {
std::vector<Command>& commands() {
  static std::vector<Command> list;
  return list;
}

void printUsage() {
  std::printf("usage: raillomer <command> [options]\n\ncommands:\n");
  for (const Command& c : commands()) std::printf("  %-18s %s\n", c.name, c.summary);
  std::printf("\n`raillomer <command> --help` describes one command.\n");
}
}  // namespace

CommandRegistration::CommandRegistration(const Command& command) { commands().push_back(command); }

}  // namespace raillomer::cli

int main(int argc, char** argv) {
  using raillomer::cli::commands;
  if (argc < 2 || std::strcmp(argv[1], "help") == 0 || std::strcmp(argv[1], "--help") == 0) {
    raillomer::cli::printUsage();
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : commands()) {
    if (std::strcmp(argv[1], c.name) == 0) return c.run(argc - 1, argv + 1);
  }
  std::fprintf(stderr, "raillomer: unknown command '%s'\n", argv[1]);
  raillomer::cli::printUsage();
  return 2;
}
