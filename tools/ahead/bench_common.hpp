// Shared by the `ahead bench` subcommands: episode selection, latency tables, JSON.
#pragma once

#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rt/latency_histogram.hpp"
#include "tools/ahead/episode_source.hpp"

namespace ahead::cli {

struct BenchEpisodeOptions {
  std::string episodes;  // empty: ha-r2r-de:HA_val_seen.json when the data folder exists, else builtin
  std::string data_dir = default_data_dir();
  int sample = 0;
  uint64_t seed = 1;
  std::string json_path;
};

void add_bench_episode_options(CLI::App* cmd, BenchEpisodeOptions& o, int default_sample);
// Loads and samples the episodes; false (message printed) on bad input or none left.
[[nodiscard]] bool load_bench_episodes(const BenchEpisodeOptions& o, const char* command, EpisodeSet& set);
// A log line (info) per 10 % for long runs.
void report_progress(size_t done, size_t total);

// {"p50", "p99", "p999", "max", "mean", "count"} in microseconds.
nlohmann::json latency_json(const rt::LatencyHistogram& h);
// "  name  p50  p99  p99.9  max  count" in microseconds.
void print_latency_row(const std::string& name, const rt::LatencyHistogram& h);
// Writes j to path (if not empty); returns the exit code.
int write_bench_json(const std::string& path, const char* command, const nlohmann::json& j);

}  // namespace ahead::cli
