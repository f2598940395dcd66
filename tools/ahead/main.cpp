// build/bin/ahead: the AHead command line. Results go to stdout; logs (spdlog, level
// --log-level) and the commands' one-line errors to stderr.
#include <cstdio>
#include <map>
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "ahead/version.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"

namespace {

const std::map<std::string, spdlog::level::level_enum> kLogLevels = {
    {"trace", spdlog::level::trace}, {"debug", spdlog::level::debug}, {"info", spdlog::level::info},
    {"warn", spdlog::level::warn},   {"error", spdlog::level::err},   {"off", spdlog::level::off}};

// The command line; what escapes it is caught in main().
int run_ahead(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("ahead"));
  spdlog::set_pattern("%^[%l]%$ %v");
  spdlog::set_level(spdlog::level::info);

  CLI::App app{"AHead: deterministic real-time controller for human-aware navigation (AHead-VLN)"};
  app.require_subcommand(1);
  app.fallthrough();  // --log-level may also follow the subcommand (set before adding them: inherited)
  int exit_code = ahead::cli::kExitOk;
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "Log level on stderr: trace, debug, info, warn, error, off")
      ->capture_default_str()
      ->check(CLI::IsMember(kLogLevels))
      ->each([](const std::string& level) { spdlog::set_level(kLogLevels.at(level)); });  // before the command runs

  CLI::App* version = app.add_subcommand("version", "Print version, commit and build settings");
  version->callback([] {
    std::printf("ahead %s (commit %s, %s, %s%s%s)\n", ahead::kVersion, ahead::kGitCommit, ahead::kBuildType,
                ahead::kCompiler, ahead::kSanitizers[0] ? ", sanitizers " : "", ahead::kSanitizers);
  });
  ahead::cli::add_bench_commands(app, exit_code);
  ahead::cli::add_config_command(app, exit_code);
  ahead::cli::add_episode_command(app, exit_code);
  ahead::cli::add_eval_commands(app, exit_code);
  ahead::cli::add_robot_commands(app, exit_code);
  ahead::cli::add_dds_commands(app, exit_code);
  ahead::cli::add_replay_command(app, exit_code);
  ahead::cli::add_scenario_command(app, exit_code);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : ahead::cli::kExitBadInput;
  }
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run_ahead(argc, argv);
  } catch (const std::exception& e) {  // a bug or exhausted memory: one line, not std::terminate
    std::fprintf(stderr, "ahead: fatal: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "ahead: fatal: unknown exception\n");
  }
  return ahead::cli::kExitFailure;
}
