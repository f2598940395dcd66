#include "firmware_like/run_replay.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdio>

#include "firmware_like/config.hpp"
#include "firmware_like/sim_episode.hpp"
#include "rt/clock.hpp"

namespace ahead::firmware {
namespace {

std::string exact(double v) {  // 17 significant digits read back to the same double
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

std::string fault_text(const sim::FaultInjection& f) {
  char text[64];
  std::snprintf(text, sizeof text, "%s@%lld.%09lld", sim::fault_kind_name(f.kind),
                static_cast<long long>(f.at_ns / 1'000'000'000), static_cast<long long>(f.at_ns % 1'000'000'000));
  return text;
}

}  // namespace

std::string run_header_yaml(const RunHeader& h) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "ahead-run";
  out << YAML::Key << "agent" << YAML::Value << h.agent;
  out << YAML::Key << "seed" << YAML::Value << h.seed;
  out << YAML::Key << "episode" << YAML::Value << h.episode_id;
  out << YAML::Key << "real_time" << YAML::Value << h.real_time;
  out << YAML::Key << "perception" << YAML::Value << h.perception;
  out << YAML::Key << "llm" << YAML::Value << h.llm;
  out << YAML::Key << "mission" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "instruction" << YAML::Value << std::string(h.mission.instruction.view());
  out << YAML::Key << "route_hint" << YAML::Value << h.mission.route_hint_enabled;
  out << YAML::Key << "route" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const hal::Point2& p : h.mission.route)
    out << YAML::Flow << YAML::BeginSeq << exact(p.x_m) << exact(p.y_m) << YAML::EndSeq;
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "faults" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const sim::FaultInjection& f : h.faults) out << fault_text(f);
  out << YAML::EndSeq;
  out << YAML::Key << "config_digest" << YAML::Value << config_digest(h.params);
  out << YAML::Key << "parameters" << YAML::Value << YAML::Literal << dump_config(h.params, false);
  out << YAML::EndMap;
  return out.c_str();
}

bool parse_run_header(const std::string& yaml, RunHeader& out, std::string& error) {
  try {
    const YAML::Node root = YAML::Load(yaml);
    if (!root.IsMap() || root["format"].as<std::string>("") != "ahead-run") {
      error = "the header is not an ahead-run header";
      return false;
    }
    RunHeader h;
    h.agent = root["agent"].as<std::string>();
    h.seed = root["seed"].as<uint64_t>();
    h.episode_id = root["episode"].as<std::string>();
    h.real_time = root["real_time"].as<bool>();
    h.perception = root["perception"].as<bool>();
    h.llm = root["llm"].as<bool>();
    const YAML::Node mission = root["mission"];
    if (!h.mission.instruction.assign(mission["instruction"].as<std::string>())) {
      error = "header: the instruction is longer than the mission's capacity";
      return false;
    }
    h.mission.route_hint_enabled = mission["route_hint"].as<bool>();
    for (const YAML::Node& p : mission["route"]) {
      if (h.mission.route.size() == hal::Mission::kMaxRouteWaypoints || !p.IsSequence() || p.size() != 2) {
        error = "header: mission.route is not a list of at most " + std::to_string(hal::Mission::kMaxRouteWaypoints) +
                " [x, y] points";
        return false;
      }
      h.mission.route.push_back({p[0].as<double>(), p[1].as<double>()});
    }
    for (const YAML::Node& f : root["faults"]) {
      sim::FaultInjection fault;
      if (!sim::parse_fault_injection(f.as<std::string>(), fault, error)) {
        error = "header: " + error;
        return false;
      }
      h.faults.push_back(fault);
    }
    if (!apply_config_text(root["parameters"].as<std::string>(), "header parameters", h.params, error)) return false;
    resolve_shared(h.params);
    const std::string digest = root["config_digest"].as<std::string>();
    if (config_digest(h.params) != digest) {
      error = "header: the parameters read back differ from the recorded ones (digest " + config_digest(h.params) +
              ", recorded " + digest + ")";
      return false;
    }
    out = std::move(h);
    return true;
  } catch (const YAML::Exception& e) {
    error = std::string("header: ") + e.what();
    return false;
  }
}

bool replay_run(const std::string& path, bool allow_truncated, ReplayReport& report, std::string& error) {
  report = ReplayReport{};
  RunRecording recording;
  if (!load_run_recording(path, allow_truncated, recording, error)) return false;
  if (!parse_run_header(recording.header_yaml, report.header, error)) {
    error = path + ": " + error;
    return false;
  }
  const RunHeader& h = report.header;
  report.truncated = recording.truncated;
  report.last_good_offset = recording.last_good_offset;
  report.end_yaml = recording.end_yaml;
  report.ticks_in_file = recording.ticks.size();
  // A real-time run that lost records replays up to the first tick it lost.
  if (!recording.lost_from_tick.empty()) {
    report.lost_ticks = true;
    report.lost_ticks_from = recording.lost_from_tick.front();
    while (!recording.ticks.empty() && recording.ticks.back().tick >= report.lost_ticks_from)
      recording.ticks.pop_back();
  }
  for (size_t i = 0; i < recording.ticks.size(); ++i) {
    if (recording.ticks[i].overflowed) {  // its record is incomplete: replay what came before
      report.overflowed = true;
      report.overflowed_tick = recording.ticks[i].tick;
      recording.ticks.resize(i);
      break;
    }
  }
  report.recorded_ticks = recording.ticks.size();
  if (recording.ticks.empty()) {
    error = path + ": no tick to replay (" + std::to_string(report.ticks_in_file) + " in the file" +
            (report.lost_ticks || report.overflowed ? ", none before its first loss or overflow)" : ")");
    return false;
  }

  EpisodeOptions options;
  options.agent = h.agent;
  options.seed = h.seed;
  options.params = h.params;
  options.perception = h.perception;
  options.faults = h.faults;
  options.replay = &recording;
  options.replay_mission = h.mission;
  options.replay_timing = h.real_time;
  if (h.llm) options.params.backend = "replay:" + path;  // the recording's own exchanges (set-up reads them from it)
  sim::Episode episode;
  episode.id = h.episode_id;
  SimEpisode run;
  if (rt::Status s = run.setup(episode, options, &error); !s) {
    error = path + ": replay set-up failed: " + (error.empty() ? s.message() : error);
    return false;
  }
  const int64_t start_ns = rt::monotonic_now_ns();
  const EpisodeOutcome outcome = run.run();
  report.wall_s = rt::ns_to_s(rt::monotonic_now_ns() - start_ns);
  report.replayed_ticks = outcome.replay_ticks;
  report.divergence = outcome.replay_divergence;
  if (report.divergence.empty() && !outcome.planner_divergence.empty()) report.divergence = outcome.planner_divergence;
  return true;
}

}  // namespace ahead::firmware
