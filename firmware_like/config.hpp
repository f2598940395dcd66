// Configuration files: the parameter table (parameters.hpp) read from and written as
// YAML (yaml-cpp). A file may nest keys (`robot: {radius_m: 0.2}`) or write them dotted
// (`robot.radius_m: 0.2`); every key is optional and falls back to its default. Bad
// input (malformed YAML, an unknown key, a wrong type, a value out of range or beyond a
// fixed capacity, inconsistent values) is one line naming the source, line and key, and
// leaves the parameters as they were.
#pragma once

#include <string>
#include <vector>

#include "firmware_like/parameters.hpp"

namespace ahead::firmware {

// Applies a YAML document; source names it in errors (a path, "-" for stdin, "--set").
[[nodiscard]] bool apply_config_text(const std::string& text, const std::string& source, Parameters& p,
                                     std::string& error);
// Reads and applies a file ("-": standard input).
[[nodiscard]] bool apply_config_file(const std::string& path, Parameters& p, std::string& error);
// Applies "name=value" (value is a YAML scalar).
[[nodiscard]] bool apply_setting(const std::string& assignment, Parameters& p, std::string& error);
// Values that are each in range but wrong together (e.g. speed_min > speed_max).
[[nodiscard]] bool check_consistency(const Parameters& p, std::string& error);

// A command-line flag that is a shorthand for one parameter (--backend -> planning.backend).
struct ParamOverride {
  std::string flag;   // named in errors: "--brain-latency"
  std::string name;   // parameter
  std::string value;  // text, taken as is (not YAML)
};

// Where a run's parameters come from, lowest precedence first: the defaults, the files in
// order, a command's own flags, then the --set settings in order.
struct ConfigSources {
  std::vector<std::string> files;
  std::vector<ParamOverride> overrides;
  std::vector<std::string> settings;  // "name=value"
};

// Loads the sources; consistency checked and shared values resolved. out is only written
// on success.
[[nodiscard]] bool load_parameters(const ConfigSources& sources, Parameters& out, std::string& error);

// The effective configuration as YAML; with comments: unit, range and description per
// key, and the fixed compile-time capacities. The output is a valid config file.
std::string dump_config(const Parameters& p, bool comments = true);
// 16 hex digits identifying the values (FNV-1a over the canonical name=value lines).
std::string config_digest(const Parameters& p);
// The known parameter closest to name (for "did you mean").
std::string closest_parameter(const std::string& name);

}  // namespace ahead::firmware
