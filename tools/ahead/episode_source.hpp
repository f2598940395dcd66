// Where episodes come from on the command line: `builtin` (the scenario suite),
// `scenarios:DIR|FILE` (scenario files: one, or a folder's *.yaml sorted), `ha-r2r-de:FILE`
// or `r2r:FILE` (resolved under DATA/HA-VLN/... when not a path), or a comma-separated
// list of those (their episodes one after the other).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "firmware_like/parameters.hpp"
#include "sim_hal/episode.hpp"
#include "sim_hal/mp3d.hpp"
#include "sim_hal/scenario_file.hpp"

namespace ahead::cli {

std::string default_data_dir();                    // $AHEAD_DATA or the compiled-in shared folder
bool data_available(const std::string& data_dir);  // the folder has the connectivity graphs

struct EpisodeSet {
  std::string spec;                            // as given
  std::string file;                            // resolved episode file ("" for builtin)
  std::vector<sim::Episode> episodes;          // loaded and built, in file order
  int excluded = 0;                            // records left out (multi-floor, ...)
  std::vector<std::string> exclusion_reasons;  // one per excluded record
  int records = 0;                             // records in the file (or scenarios)
};

// Loads every episode of the spec, or only `only_index` (file record index) if >= 0.
// false with a one-line error (naming the file) on bad input.
[[nodiscard]] bool load_episode_set(const std::string& spec, const std::string& data_dir, int only_index,
                                    EpisodeSet& out, std::string& error, const sim::Mp3dWorldParams& world = {},
                                    const sim::ScenarioCheck& check = {});
// Why these agents cannot run with these parameters' route hint switched off (the
// zero-shot setting: only AHead agents on a language model can), or "" when they can.
std::string zero_shot_error(const firmware::Parameters& params, const std::vector<std::string>& agents);
// What scenario files are checked against in a run with these parameters (radii).
sim::ScenarioCheck scenario_check(const firmware::Parameters& params);
// Every source of the spec is a Matterport episode file (ha-r2r-de: or r2r:).
bool only_matterport_sources(const std::string& spec);

// The options of a command that runs one episode (episode, robot): which episode, the
// agent and the seed.
struct OneEpisodeOptions {
  std::string scenario;       // a built-in scenario, or
  std::string scenario_file;  // a scenario file, or
  std::string episodes;       // an episode file spec with
  int index = -1;             // its record index
  std::string data_dir = default_data_dir();
  std::string agent;
  uint64_t seed = 1;
};
void add_one_episode_options(CLI::App* cmd, OneEpisodeOptions& o, const std::string& default_agent);
// The episode: exactly one of the scenario, the scenario file or record `index` of the
// file. false with a one-line error.
[[nodiscard]] bool load_one_episode(const OneEpisodeOptions& o, const firmware::Parameters& params, sim::Episode& out,
                                    std::string& error);

// Keeps n episodes drawn with the seed (a seeded shuffle, then file order restored);
// all of them when n <= 0 or n >= the number loaded.
void sample_episodes(EpisodeSet& set, int n, uint64_t seed);

}  // namespace ahead::cli
