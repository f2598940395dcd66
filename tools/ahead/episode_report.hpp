// The report of one controller run (`ahead episode`, `ahead robot`): the summary on
// stdout, the JSON file, and the stop signals that end a run cleanly.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "firmware_like/sim_episode.hpp"

namespace ahead::cli {

// SIGINT / SIGTERM end the run at the next tick: the loop sends zero, disables the base,
// stops the threads (aborting LLM requests in flight) and writes its outputs. A second
// signal ends the process at once.
extern std::atomic<int> g_signal;  // the signal that asked to stop (0: none)
void install_stop_signals();

// signo: the stop signal (g_signal) when the run was interrupted.
void print_episode_outcome(const firmware::SimEpisode& run, const firmware::EpisodeOutcome& outcome,
                           const std::string& agent, uint64_t seed, int signo);
// --record-run FILE: its size, rate and losses on stdout; false (the error on stderr) when
// writing it failed.
bool report_run_recording(const std::string& path, const firmware::EpisodeOutcome& outcome);
// What the LLM Brain's requests carried (null when it made none: the offline backend);
// its render times measure the host.
nlohmann::json brain_prompt_json(const planning::PromptStats& stats);
// Per stage, its worst compute time in us (CLOCK_MONOTONIC, every mode): "stage_worst_us".
nlohmann::json stage_worst_us_json(const firmware::EpisodeOutcome& outcome);
nlohmann::json episode_json(const firmware::SimEpisode& run, const firmware::EpisodeOutcome& outcome,
                            const std::string& agent, uint64_t seed, int signo);

}  // namespace ahead::cli
