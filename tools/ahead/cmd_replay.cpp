// `ahead replay FILE`: re-runs the controller from a run recording (`--record-run`) on the
// recorded HAL, without the simulator or an LLM, and checks that every tick's outputs are
// bit-identical to the recorded ones; prints the first tick that differs.
// `ahead mcap-info FILE`: an MCAP file's channels, message counts and duration.
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "firmware_like/mcap.hpp"

#include "firmware_like/run_replay.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/output.hpp"
#include "tools/ahead/report.hpp"

namespace ahead::cli {
namespace {

struct ReplayCliOptions {
  std::string path;
  bool allow_truncated = false;
  std::string json_path;
};

int run_replay_command(const ReplayCliOptions& o) {
  if (const std::string why = output_folder_error(o.json_path); !why.empty()) {
    std::fprintf(stderr, "ahead replay: %s\n", why.c_str());
    return kExitBadInput;
  }
  firmware::ReplayReport report;
  std::string error;
  if (!firmware::replay_run(o.path, o.allow_truncated, report, error)) {
    std::fprintf(stderr, "ahead replay: %s\n", error.c_str());
    return kExitBadInput;
  }
  const firmware::RunHeader& h = report.header;
  std::printf("replay %s: agent %s, seed %llu, episode %s (%s%s), %llu ticks recorded\n", o.path.c_str(),
              h.agent.c_str(), static_cast<unsigned long long>(h.seed), h.episode_id.c_str(),
              h.real_time ? "recorded in real time" : "recorded in lockstep", h.llm ? ", LLM answers recorded" : "",
              static_cast<unsigned long long>(report.recorded_ticks));
  if (report.truncated) {
    std::printf("  the file is cut short after byte %llu: replaying the whole ticks before it\n",
                static_cast<unsigned long long>(report.last_good_offset));
  }
  if (report.lost_ticks) {
    std::printf(
        "  the recording lost ticks from tick %llu on (real time, the writer fell behind): replaying up to it\n",
        static_cast<unsigned long long>(report.lost_ticks_from));
  }
  if (report.overflowed) {
    std::printf(
        "  tick %llu is past a recording capacity (HAL calls, clock reads or frames per tick): replaying up "
        "to it\n",
        static_cast<unsigned long long>(report.overflowed_tick));
  }
  if (report.recorded_ticks < report.ticks_in_file) {
    std::printf("  %llu of the file's %llu ticks are replayable\n",
                static_cast<unsigned long long>(report.recorded_ticks),
                static_cast<unsigned long long>(report.ticks_in_file));
  }
  const bool identical = report.divergence.empty();
  if (identical) {
    std::printf(
        "  bit-identical: %llu of %llu ticks (HAL calls and commands, candidate paths, tracks, SOGM, S_k/R_k, "
        "primitive, failsafe state) in %.2f s\n",
        static_cast<unsigned long long>(report.replayed_ticks), static_cast<unsigned long long>(report.recorded_ticks),
        report.wall_s);
  } else {
    std::printf("  DIFFERS: %s\n  (%llu ticks matched before it)\n", report.divergence.c_str(),
                static_cast<unsigned long long>(report.replayed_ticks));
  }
  if (!o.json_path.empty()) {
    const nlohmann::json j = {{"file", o.path},
                              {"agent", h.agent},
                              {"seed", h.seed},
                              {"episode", h.episode_id},
                              {"real_time", h.real_time},
                              {"recorded_ticks", report.recorded_ticks},
                              {"replayed_ticks", report.replayed_ticks},
                              {"identical", identical},
                              {"divergence", report.divergence},
                              {"ticks_in_file", report.ticks_in_file},
                              {"lost_ticks_from", report.lost_ticks ? nlohmann::json(report.lost_ticks_from) : nullptr},
                              {"overflowed_tick", report.overflowed ? nlohmann::json(report.overflowed_tick) : nullptr},
                              {"truncated", report.truncated},
                              {"last_good_offset", report.last_good_offset},
                              {"wall_s", report.wall_s}};
    if (!write_json_file(o.json_path, j, error)) {
      std::fprintf(stderr, "ahead replay: %s\n", error.c_str());
      return kExitFailure;
    }
  }
  return identical ? kExitOk : kExitFailure;
}

struct McapInfoCliOptions {
  std::string path;
  std::string json_path;
};

// Reads the file from the start (as a replay does), so a cut-short file lists what it holds.
int run_mcap_info_command(const McapInfoCliOptions& o) {
  if (const std::string why = output_folder_error(o.json_path); !why.empty()) {
    std::fprintf(stderr, "ahead mcap-info: %s\n", why.c_str());
    return kExitBadInput;
  }
  std::map<uint16_t, uint64_t> counts, bytes;
  mcap::ReadSummary summary;
  std::string error;
  const auto count = [&](const mcap::Channel& channel, const mcap::MessageView& m, std::string&) {
    ++counts[channel.id];
    bytes[channel.id] += m.size;
    return true;
  };
  if (!mcap::read_file(o.path, count, summary, error)) {
    std::fprintf(stderr, "ahead mcap-info: %s\n", error.c_str());
    return kExitBadInput;
  }
  std::map<uint16_t, std::string> schema_names;
  for (const mcap::Schema& s : summary.schemas) schema_names[s.id] = s.name;
  const double duration_s = static_cast<double>(summary.last_log_time_ns - summary.first_log_time_ns) * 1e-9;
  std::printf("%s: profile '%s', library '%s', %llu messages, %.3f s (log time %.3f .. %.3f s)%s\n", o.path.c_str(),
              summary.profile.c_str(), summary.library.c_str(), static_cast<unsigned long long>(summary.message_count),
              duration_s, static_cast<double>(summary.first_log_time_ns) * 1e-9,
              static_cast<double>(summary.last_log_time_ns) * 1e-9,
              summary.truncated
                  ? ("; CUT SHORT: whole records up to byte " + std::to_string(summary.last_good_offset)).c_str()
                  : "");
  std::printf("  %-32s %-26s %-20s %9s %12s\n", "topic", "schema", "encoding", "messages", "bytes");
  nlohmann::json channels = nlohmann::json::array();
  for (const mcap::Channel& c : summary.channels) {
    const std::string schema = schema_names.count(c.schema_id) != 0 ? schema_names[c.schema_id] : "";
    std::printf("  %-32s %-26s %-20s %9llu %12llu\n", c.topic.c_str(), schema.c_str(), c.message_encoding.c_str(),
                static_cast<unsigned long long>(counts[c.id]), static_cast<unsigned long long>(bytes[c.id]));
    channels.push_back({{"topic", c.topic},
                        {"schema", schema},
                        {"encoding", c.message_encoding},
                        {"messages", counts[c.id]},
                        {"bytes", bytes[c.id]}});
  }
  if (!o.json_path.empty()) {
    const nlohmann::json j = {{"file", o.path},
                              {"messages", summary.message_count},
                              {"duration_s", duration_s},
                              {"complete", summary.complete},
                              {"truncated", summary.truncated},
                              {"last_good_offset", summary.last_good_offset},
                              {"channels", channels}};
    if (!write_json_file(o.json_path, j, error)) {
      std::fprintf(stderr, "ahead mcap-info: %s\n", error.c_str());
      return kExitFailure;
    }
  }
  return kExitOk;
}

}  // namespace

void add_replay_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<ReplayCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Re-run the controller from a run recording (--record-run) without the simulator or an LLM and check that every "
      "tick's outputs are bit-identical; exit 1 naming the first tick that differs");
  cmd->add_option("file", o->path, "The recording (ahead episode/robot --record-run FILE)")->required();
  cmd->add_flag("--allow-truncated", o->allow_truncated,
                "Replay a file cut short (a crashed run) up to its last whole record");
  cmd->add_option("--json", o->json_path, "Write the verdict as JSON");
  cmd->callback([o, &exit_code] { exit_code = run_replay_command(*o); });

  auto info = std::make_shared<McapInfoCliOptions>();
  CLI::App* info_cmd = app.add_subcommand(
      "mcap-info", "List an MCAP file's channels (topic, schema, encoding), message counts and duration");
  info_cmd->add_option("file", info->path, "The MCAP file (e.g. ahead episode --record-run FILE.mcap)")->required();
  info_cmd->add_option("--json", info->json_path, "Write the listing as JSON");
  info_cmd->callback([info, &exit_code] { exit_code = run_mcap_info_command(*info); });
}

}  // namespace ahead::cli
