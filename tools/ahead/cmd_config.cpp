// `ahead config`: the parameter table as YAML. --dump prints the effective configuration
// (defaults, --config files, --set) with unit, range and description per key; its output
// is itself a valid configuration file. --check validates files without running anything.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "firmware_like/config.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/config_options.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {
namespace {

struct ConfigCommandOptions {
  ConfigCliOptions config;
  bool dump = false;
  bool no_comments = false;
  std::vector<std::string> check;
};

int run_config_command(const ConfigCommandOptions& o) {
  if (o.dump == !o.check.empty()) {
    std::fprintf(stderr, "ahead config: give --dump or --check FILE\n");
    return kExitBadInput;
  }
  std::string error;
  if (!o.check.empty()) {
    for (const std::string& file : o.check) {
      // Each file on its own over the defaults, as a run with --config FILE would read it.
      firmware::ConfigSources sources;
      sources.files = {file};
      firmware::Parameters p;
      if (!firmware::load_parameters(sources, p, error)) {
        std::fprintf(stderr, "ahead config: %s\n", error.c_str());
        return kExitBadInput;
      }
      std::printf("%s: ok (digest %s)\n", file.c_str(), firmware::config_digest(p).c_str());
    }
    return kExitOk;
  }
  firmware::Parameters p;
  if (!load_cli_parameters(o.config, {}, p, error)) {
    std::fprintf(stderr, "ahead config: %s\n", error.c_str());
    return kExitBadInput;
  }
  std::fputs(firmware::dump_config(p, !o.no_comments).c_str(), stdout);
  return kExitOk;
}

}  // namespace

void add_config_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ConfigCommandOptions>();
  CLI::App* cmd =
      app.add_subcommand("config", "Print the effective configuration (--dump) or validate files (--check)");
  cmd->add_flag("--dump", o->dump,
                "Print every parameter as YAML, with unit, range and description (a valid config file)");
  cmd->add_flag("--no-comments", o->no_comments, "--dump: values only");
  cmd->add_option("--check", o->check,
                  "Validate configuration files (\"-\": standard input); exit 2 on the first error")
      ->take_all();
  add_config_options(cmd, o->config);
  cmd->callback([o, &exit_code] { exit_code = run_config_command(*o); });
}

}  // namespace ahead::cli
