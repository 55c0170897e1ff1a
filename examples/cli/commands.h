#pragma once
// Sub-commands of the `raillomer` command line. Each lives in its own file in examples/cli and
// returns the process exit code (0 success, 1 runtime or data error, 2 usage error).
namespace raillomer::cli {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);  // argv[0] is the sub-command name
};

// Registers a sub-command at static-initialisation time (all files are linked into one binary).
struct CommandRegistration {
  explicit CommandRegistration(const Command& command);
};

}  // namespace raillomer::cli
