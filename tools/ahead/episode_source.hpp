// Where episodes come from on the command line: `builtin` (the scenario suite),
// `ha-r2r-de:FILE` or `r2r:FILE` (resolved under DATA/HA-VLN/... when not a path).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "firmware_like/parameters.hpp"
#include "sim_hal/episode.hpp"
#include "sim_hal/mp3d.hpp"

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
                                    EpisodeSet& out, std::string& error, const sim::Mp3dWorldParams& world = {});

// One episode: a built-in scenario (scenario) or record `index` of an episode file
// (episodes); exactly one of the two. false with a one-line error.
[[nodiscard]] bool load_one_episode(const std::string& scenario, const std::string& episodes, int index,
                                    const std::string& data_dir, const firmware::Parameters& params, sim::Episode& out,
                                    std::string& error);

// Keeps n episodes drawn with the seed (a seeded shuffle, then file order restored);
// all of them when n <= 0 or n >= the number loaded.
void sample_episodes(EpisodeSet& set, int n, uint64_t seed);

}  // namespace ahead::cli
