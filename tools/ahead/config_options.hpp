// Command-line options shared by every command that runs the controller (episode, eval,
// bench, config): configuration files (--config, repeatable), single settings (--set
// name=value, repeatable) and the planner shorthands (--backend, --brain-latency, ...),
// each of which is one parameter of the table. Precedence, lowest first: built-in
// defaults, --config files in order, shorthand flags, --set in order.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "firmware_like/config.hpp"

namespace ahead::cli {

struct ConfigCliOptions {
  std::vector<std::string> files;
  std::vector<std::string> settings;
  // Shorthands: unset means the configuration's value.
  std::optional<std::string> backend, llm_url, brain_model, cerebellum_model, api_key_env, schema_placement;
  std::optional<std::string> brain_latency_s, cerebellum_latency_s;
  std::optional<std::string> brain_images;  // "on" | "off"
  std::optional<std::string> pra;           // "analytic" | "learned"
  std::string record_path;                  // --record (a run option, not a parameter)
};

void add_config_options(CLI::App* cmd, ConfigCliOptions& o);   // --config, --set
void add_planner_options(CLI::App* cmd, ConfigCliOptions& o);  // --backend, --record, --llm-url, ..., --pra
void add_pra_option(CLI::App* cmd, ConfigCliOptions& o);       // --pra (in add_planner_options too)
// Loads the parameters (command_flags: the command's own shorthands, e.g. --no-route-hint)
// and checks what the table cannot (a replay file exists, --record needs openai); false
// with a one-line error. A learned PRA's weights are loaded once here: an error under
// planning.pra.on_weights_error refuse fails; under analytic it is logged once and the
// parameters select the analytic PRA (pra_selection.fallback_reason says why).
[[nodiscard]] bool load_cli_parameters(const ConfigCliOptions& o, std::vector<firmware::ParamOverride> command_flags,
                                       firmware::Parameters& out, std::string& error);

}  // namespace ahead::cli
