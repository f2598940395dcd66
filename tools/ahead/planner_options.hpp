// Command-line options for the planner backend, shared by `episode` and `eval`.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "firmware_like/sim_episode.hpp"

namespace ahead::cli {

struct PlannerCliOptions {
  std::string backend = "offline";
  std::string record_path;
  std::string llm_url = planning::OpenAiConfig{}.base_url;
  std::string brain_model = planning::OpenAiConfig{}.brain_model;
  std::string cerebellum_model = planning::OpenAiConfig{}.cerebellum_model;
  std::string api_key_env = planning::OpenAiConfig{}.api_key_env;
  std::string schema_placement = "response_format";
  double brain_latency_s = 1.5;
  double cerebellum_latency_s = 0.8;
};

void add_planner_options(CLI::App* cmd, PlannerCliOptions& o);
// Fills the episode options; false with a one-line error for bad values.
[[nodiscard]] bool apply_planner_options(const PlannerCliOptions& o, firmware::EpisodeOptions& out, std::string& error);

}  // namespace ahead::cli
