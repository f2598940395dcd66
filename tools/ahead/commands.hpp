// Subcommand registration: each command file adds its subcommands to the app and sets
// the exit code through the callback.
#pragma once

#include <CLI/CLI.hpp>

namespace ahead::cli {

void add_bench_commands(CLI::App& app, int& exit_code);
void add_config_command(CLI::App& app, int& exit_code);
void add_episode_command(CLI::App& app, int& exit_code);
void add_eval_commands(CLI::App& app, int& exit_code);
void add_robot_commands(CLI::App& app, int& exit_code);  // robot, base-emulator
void add_replay_command(CLI::App& app, int& exit_code);
void add_dds_commands(CLI::App& app, int& exit_code);  // monitor, command, dds-keys
void add_scenario_command(CLI::App& app, int& exit_code);
// Under `bench` (called by add_bench_commands).
void add_perception_bench_commands(CLI::App& bench, int& exit_code);
void add_planning_bench_commands(CLI::App& bench, int& exit_code);
void add_latency_bench_command(CLI::App& bench, int& exit_code);

}  // namespace ahead::cli
