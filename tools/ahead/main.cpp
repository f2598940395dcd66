// build/bin/ahead: the AHead command line.
#include <cstdio>

#include <CLI/CLI.hpp>

#include "ahead/version.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"

int main(int argc, char** argv) {
  CLI::App app{"AHead: deterministic real-time controller for human-aware navigation (AHead-VLN)"};
  app.require_subcommand(1);
  int exit_code = ahead::cli::kExitOk;

  CLI::App* version = app.add_subcommand("version", "Print version, commit and build settings");
  version->callback([] {
    std::printf("ahead %s (commit %s, %s, %s%s%s)\n", ahead::kVersion, ahead::kGitCommit, ahead::kBuildType,
                ahead::kCompiler, ahead::kSanitizers[0] ? ", sanitizers " : "", ahead::kSanitizers);
  });
  ahead::cli::add_bench_commands(app, exit_code);
  ahead::cli::add_config_command(app, exit_code);
  ahead::cli::add_episode_command(app, exit_code);
  ahead::cli::add_eval_commands(app, exit_code);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : ahead::cli::kExitBadInput;
  }
  return exit_code;
}
