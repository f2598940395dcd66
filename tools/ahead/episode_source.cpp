#include "tools/ahead/episode_source.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>

#include "rt/random.hpp"

#include "ahead/version.hpp"
#include "firmware_like/sim_episode.hpp"
#include "sim_hal/scenario_file.hpp"
#include "sim_hal/scenarios.hpp"

namespace ahead::cli {

std::string default_data_dir() {
  const char* env = std::getenv("AHEAD_DATA");
  return env && *env ? env : kDefaultDataDir;
}

bool data_available(const std::string& data_dir) {
  return std::filesystem::is_directory(data_dir + "/Matterport3DSimulator/connectivity");
}

namespace {

// Scenario files: one, or every *.yaml of a folder (sorted). All are checked before any
// is used, so a bad file stops the run before it starts.
bool load_scenario_source(const std::string& path, int only_index, EpisodeSet& out, std::string& error,
                          const sim::ScenarioCheck& check) {
  std::vector<std::string> files;
  if (!sim::list_scenario_files(path, files, error)) return false;
  out.file = path;
  out.records = static_cast<int>(files.size());
  if (only_index >= out.records) {
    error = path + ": index " + std::to_string(only_index) + " out of range (" + std::to_string(out.records) +
            " scenario files)";
    return false;
  }
  for (size_t i = 0; i < files.size(); ++i) {
    if (only_index >= 0 && static_cast<int>(i) != only_index) continue;
    sim::Scenario scenario;
    if (!sim::load_scenario_file(files[i], scenario, error, check)) return false;
    out.episodes.push_back(std::move(scenario.episode));
  }
  return true;
}

// Scenario names identify their results: two files (or sources) with the same one would
// be two different worlds under one id.
bool unique_scenario_ids(const EpisodeSet& set, std::string& error) {
  std::set<std::string> ids;
  for (const sim::Episode& e : set.episodes) {
    if ((e.id.starts_with("scenario:") || e.id.starts_with("builtin:")) && !ids.insert(e.id).second) {
      error = "--episodes '" + set.spec + "': the episode " + e.id +
              " comes twice (two scenario files with the same name:, or a source given twice)";
      return false;
    }
  }
  return true;
}

bool load_one_source(const std::string& spec, const std::string& data_dir, int only_index, EpisodeSet& out,
                     std::string& error, const sim::Mp3dWorldParams& world, const sim::ScenarioCheck& check) {
  out = EpisodeSet{};
  out.spec = spec;
  if (spec.starts_with("scenarios:") && spec.size() > 10)
    return load_scenario_source(spec.substr(10), only_index, out, error, check) && unique_scenario_ids(out, error);
  if (spec == "builtin") {
    const auto& scenarios = sim::builtin_scenarios();
    out.records = static_cast<int>(scenarios.size());
    for (size_t i = 0; i < scenarios.size(); ++i) {
      if (only_index >= 0 && static_cast<int>(i) != only_index) continue;
      sim::Episode e;
      if (!sim::make_builtin_scenario(scenarios[i].name, e, error)) return false;
      out.episodes.push_back(std::move(e));
    }
    if (only_index >= out.records) {
      error =
          "builtin: index " + std::to_string(only_index) + " out of range (0.." + std::to_string(out.records - 1) + ")";
      return false;
    }
    return true;
  }
  const size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  if (colon == std::string::npos || (kind != "ha-r2r-de" && kind != "r2r") || colon + 1 == spec.size()) {
    error = "--episodes '" + spec + "': expected builtin, scenarios:DIR|FILE, ha-r2r-de:FILE or r2r:FILE";
    return false;
  }
  // A file given by its path is checked first (its own errors name it); the worlds need
  // the data folder in any case.
  const std::string file = spec.substr(colon + 1);
  const bool data_folder = std::filesystem::is_directory(data_dir);
  const std::string no_data = "data folder " + data_dir + " does not exist (pass --data DIR or set AHEAD_DATA)";
  if (!data_folder && !std::filesystem::exists(file)) {
    error = no_data;
    return false;
  }
  const auto format = kind == "r2r" ? sim::EpisodeFormat::kR2r : sim::EpisodeFormat::kHaR2rDe;
  out.file = sim::resolve_episode_file(data_dir, format, file);
  std::vector<sim::EpisodeRecord> records;
  if (!sim::read_episode_file(out.file, records, error)) return false;
  if (!data_folder) {
    error = no_data;
    return false;
  }
  out.records = static_cast<int>(records.size());
  if (only_index >= out.records) {
    error = out.file + ": index " + std::to_string(only_index) + " out of range (file has " +
            std::to_string(out.records) + " episodes)";
    return false;
  }
  sim::Mp3dDataset dataset(data_dir, world);
  if (!dataset.load_annotations(error)) return false;
  for (const sim::EpisodeRecord& record : records) {
    if (only_index >= 0 && record.index != only_index) continue;
    sim::Episode e;
    std::string message;
    switch (dataset.build_episode(record, out.file, e, message)) {
      case sim::BuildOutcome::kOk: out.episodes.push_back(std::move(e)); break;
      case sim::BuildOutcome::kExcluded:
        ++out.excluded;
        out.exclusion_reasons.push_back("episode " + std::to_string(record.index) + " (path_id " +
                                        std::to_string(record.path_id) + "): " + message);
        break;
      case sim::BuildOutcome::kError: error = message; return false;
    }
  }
  return true;
}

}  // namespace

std::string zero_shot_error(const firmware::Parameters& params, const std::vector<std::string>& agents) {
  if (params.sim.route_hint) return "";
  for (const std::string& name : agents) {
    firmware::AgentSpec spec;
    if (firmware::agent_spec(name, spec) && !spec.hierarchical)
      return "--no-route-hint (sim.route_hint=false): agent '" + name +
             "' follows the route hint and has no language model; use the AHead agents (ahead, ahead-*)";
  }
  if (params.backend == "offline")
    return "--no-route-hint (sim.route_hint=false): the offline planner finds its way by the route hint and cannot "
           "read the instruction; the zero-shot setting needs a language model (--backend openai, or replay:FILE)";
  return "";
}

sim::ScenarioCheck scenario_check(const firmware::Parameters& params) {
  return {params.sim.base.radius_m, params.sim.crowd.radius_m};
}

bool load_episode_set(const std::string& spec, const std::string& data_dir, int only_index, EpisodeSet& out,
                      std::string& error, const sim::Mp3dWorldParams& world, const sim::ScenarioCheck& check) {
  if (spec.find(',') == std::string::npos) return load_one_source(spec, data_dir, only_index, out, error, world, check);
  if (only_index >= 0) {
    error = "--index needs a single episode source, not the list '" + spec + "'";
    return false;
  }
  out = EpisodeSet{};
  out.spec = spec;
  std::stringstream list(spec);
  for (std::string part; std::getline(list, part, ',');) {
    EpisodeSet one;
    if (!load_one_source(part, data_dir, -1, one, error, world, check)) return false;
    out.file += (out.file.empty() ? "" : ",") + one.file;
    for (sim::Episode& e : one.episodes) out.episodes.push_back(std::move(e));
    out.excluded += one.excluded;
    out.records += one.records;
    for (std::string& reason : one.exclusion_reasons) out.exclusion_reasons.push_back(part + ": " + reason);
  }
  return unique_scenario_ids(out, error);
}

bool only_matterport_sources(const std::string& spec) {
  std::stringstream list(spec);
  for (std::string part; std::getline(list, part, ',');) {
    if (!part.starts_with("ha-r2r-de:") && !part.starts_with("r2r:")) return false;
  }
  return true;
}

void sample_episodes(EpisodeSet& set, int n, uint64_t seed) {
  if (n <= 0 || static_cast<size_t>(n) >= set.episodes.size()) return;
  std::vector<size_t> order(set.episodes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  rt::Rng rng(rt::derive_seed(seed, 77));
  for (size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[rng.below(i + 1)]);
  order.resize(static_cast<size_t>(n));
  std::sort(order.begin(), order.end());
  std::vector<sim::Episode> kept;
  kept.reserve(order.size());
  for (size_t i : order) kept.push_back(std::move(set.episodes[i]));
  set.episodes = std::move(kept);
}

void add_one_episode_options(CLI::App* cmd, OneEpisodeOptions& o, const std::string& default_agent) {
  o.agent = default_agent;
  cmd->add_option("--scenario", o.scenario, "Built-in scenario (ahead episode --list-scenarios)");
  cmd->add_option("--scenario-file", o.scenario_file, "Scenario file (YAML, docs/scenarios.md)");
  cmd->add_option("--episodes", o.episodes, "Episode file: ha-r2r-de:FILE or r2r:FILE (with --index)");
  cmd->add_option("--index", o.index, "Record index in the episode file");
  cmd->add_option("--data", o.data_dir, "Data folder (Matterport3DSimulator/, HA-VLN/)")->capture_default_str();
  cmd->add_option("--agent", o.agent, "Agent")
      ->capture_default_str()
      ->check(CLI::IsMember(firmware::episode_agent_names()));
  cmd->add_option("--seed", o.seed, "Seed (people, noise)")->capture_default_str();
}

bool load_one_episode(const OneEpisodeOptions& o, const firmware::Parameters& params, sim::Episode& out,
                      std::string& error) {
  const std::string& scenario = o.scenario;
  const std::string& episodes = o.episodes;
  if (!scenario.empty() + !o.scenario_file.empty() + !episodes.empty() != 1) {
    error = "give exactly one of --scenario NAME, --scenario-file FILE or --episodes SPEC";
    return false;
  }
  if (!scenario.empty()) return sim::make_builtin_scenario(scenario, out, error);
  if (!o.scenario_file.empty()) {
    sim::Scenario file;
    if (!sim::load_scenario_file(o.scenario_file, file, error, scenario_check(params))) return false;
    out = std::move(file.episode);
    return true;
  }
  if (o.index < 0) {
    error = "--episodes needs --index I (the record in the file)";
    return false;
  }
  EpisodeSet set;
  if (!load_episode_set(episodes, o.data_dir, o.index, set, error, params.mp3d, scenario_check(params))) return false;
  if (set.episodes.empty()) {
    error = set.file + ": " + (set.exclusion_reasons.empty() ? "no such episode" : set.exclusion_reasons[0]) +
            " (excluded)";
    return false;
  }
  out = std::move(set.episodes.front());
  return true;
}

}  // namespace ahead::cli
