// `ahead monitor`: the controller's telemetry, plans and risk reports off DDS, as a live
// table or JSON lines. `ahead command`: one operator command, acknowledged in the
// controller's telemetry. `ahead dds-keys`: DDS Security's CAs, identities and signed
// documents (cmd_dds_keys.cpp). docs/dds.md.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include "firmware_like/dds/dds_bridge.hpp"
#include "rt/time.hpp"
#include "tools/ahead/commands.hpp"
#include "tools/ahead/config_options.hpp"
#include "tools/ahead/dds_options.hpp"
#include "tools/ahead/episode_report.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {

void add_dds_keys_command(CLI::App& app, int& exit_code);  // cmd_dds_keys.cpp

namespace {

constexpr int kExitNoController = 3;

struct MonitorCliOptions {
  DdsCliOptions dds;
  ConfigCliOptions config;
  bool json = false;
  double duration_s = -1.0;
  double wait_s = 3.0;
  int count = -1;
};

std::string fixed(double v, int decimals) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", decimals, v);
  return text;
}

// The live table: the newest telemetry, plan and risk report.
void print_table(const nlohmann::json& t, const nlohmann::json& plan, const nlohmann::json& risk, bool tty) {
  if (tty) std::printf("\033[H\033[2J");
  const auto& f = t["failsafe"];
  std::printf("t %s s  tick %s  pose (%s, %s) m %s rad  v %s m/s %s rad/s\n", fixed(t["t_s"], 2).c_str(),
              t["tick"].dump().c_str(), fixed(t["pose"][0], 2).c_str(), fixed(t["pose"][1], 2).c_str(),
              fixed(t["pose"][2], 2).c_str(), fixed(t["velocity"][0], 2).c_str(), fixed(t["velocity"][1], 2).c_str());
  std::printf("failsafe %s (last reason %s, %s transitions)%s%s  base %s faults 0x%04x\n",
              f["state"].get<std::string>().c_str(), f["reason"].get<std::string>().c_str(),
              f["transitions"].dump().c_str(), f["operator_estop"].get<bool>() ? "  OPERATOR E-STOP" : "",
              f["operator_hold"].get<bool>() ? "  HELD (stop command)" : "",
              t["base"]["state"].get<std::string>().c_str(), t["base"]["fault_bits"].get<unsigned>());
  std::printf("tick %s us (worst %s us)  deadline misses %s  cycle slips %s  fallbacks %s  reflex ticks %s\n",
              fixed(t["tick_us"], 0).c_str(), fixed(t["tick_worst_us"], 0).c_str(), t["deadline_misses"].dump().c_str(),
              t["cycle_slips"].dump().c_str(), t["fallbacks"].dump().c_str(), t["reflex_ticks"].dump().c_str());
  std::printf("%-18s %10s %10s %8s\n", "stage", "last us", "worst us", "misses");
  for (const auto& s : t["stages"])
    std::printf("%-18s %10s %10s %8s\n", s["name"].get<std::string>().c_str(),
                s["last_us"].is_null() ? "-" : fixed(s["last_us"], 0).c_str(), fixed(s["worst_us"], 0).c_str(),
                s["misses"].dump().c_str());
  std::printf("primitive %s %s  selected path %s  commands: %s accepted, %s refused (%s)  last: %s %s\n",
              t["primitive"]["action"].get<std::string>().c_str(), fixed(t["primitive"]["value"], 2).c_str(),
              t["selected_path"].dump().c_str(), t["commands_accepted"].dump().c_str(),
              t["commands_rejected"].dump().c_str(), t["secure"].get<bool>() ? "DDS Security on" : "e-stop only",
              t["command_ack"]["command"].get<std::string>().c_str(),
              t["command_ack"]["reason"].get<std::string>().c_str());
  if (!plan.is_null()) {
    std::string script;
    for (const auto& p : plan["script"]) script += " " + p["action"].get<std::string>() + " " + fixed(p["value"], 2);
    std::printf("plan (context %s, %s): %s %s, latency %s s:%s\n  Brain: %s\n", plan["context_id"].dump().c_str(),
                plan["reason"].get<std::string>().c_str(), plan["choice"].get<std::string>().c_str(),
                plan["direction"].get<std::string>().c_str(), fixed(plan["decision_latency_s"], 2).c_str(),
                script.c_str(), plan["brain_reason"].get<std::string>().c_str());
  }
  if (!risk.is_null()) {
    for (const auto& p : risk["paths"])
      std::printf("  path %s %-40s risk %-6s %zu events\n", p["path"].dump().c_str(),
                  p["direction"].get<std::string>().c_str(), p["level"].get<std::string>().c_str(), p["events"].size());
  }
  std::fflush(stdout);
}

int run_monitor(const MonitorCliOptions& o) {
  std::string error;
  firmware::Parameters params;
  if (!load_cli_parameters(o.config, {}, params, error)) {
    std::fprintf(stderr, "ahead monitor: %s\n", error.c_str());
    return kExitBadInput;
  }
  apply_dds_options(o.dds, params);
  firmware::dds::Client client;
  if (!client.open(params.dds, security_files(o.dds, "monitor"), false, error)) {
    std::fprintf(stderr, "ahead monitor: %s\n", error.c_str());
    return kExitBadInput;
  }
  install_stop_signals();
  const bool tty = isatty(STDOUT_FILENO) != 0 && !o.json;
  const int64_t start = rt::monotonic_now_ns();
  const int64_t end = o.duration_s < 0 ? INT64_MAX : start + rt::s_to_ns(o.duration_s);
  int64_t last_seen = start;
  bool said_none = false;
  int telemetry = 0;
  nlohmann::json plan, risk;
  while (g_signal.load() == 0 && rt::monotonic_now_ns() < end && (o.count < 0 || telemetry < o.count)) {
    for (nlohmann::json& j : client.take(100'000'000)) {
      last_seen = rt::monotonic_now_ns();
      said_none = false;
      const std::string topic = j["topic"];
      if (o.json) {  // text from an LLM may hold invalid UTF-8: replaced, not an exception
        std::printf("%s\n", j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
        std::fflush(stdout);
      }
      if (topic == "plan")
        plan = std::move(j);
      else if (topic == "risk_report")
        risk = std::move(j);
      else {
        ++telemetry;
        if (!o.json) print_table(j, plan, risk, tty);
      }
    }
    if (!said_none && rt::monotonic_now_ns() - last_seen > rt::s_to_ns(o.wait_s)) {
      std::fprintf(stderr,
                   "ahead monitor: no controller seen on DDS domain %u for %.1f s (%u matched; is it running with "
                   "--dds, on this domain%s?)\n",
                   params.dds.domain_id, o.wait_s, client.controllers_matched(),
                   o.dds.secure_dir.empty() ? ", without --dds-secure" : ", with the same --dds-secure keys");
      said_none = true;
    }
  }
  return telemetry > 0 ? kExitOk : kExitNoController;
}

struct CommandCliOptions {
  DdsCliOptions dds;
  ConfigCliOptions config;
  std::string instruction;
  bool start = false, stop = false, estop = false, clear_faults = false;
  double timeout_s = 5.0;
};

int run_command(const CommandCliOptions& o) {
  using firmware::CommandCode;
  const int given = static_cast<int>(!o.instruction.empty()) + o.start + o.stop + o.estop + o.clear_faults;
  if (given != 1) {
    std::fprintf(stderr,
                 "ahead command: give exactly one of --instruction, --start, --stop, --estop, --clear-faults\n");
    return kExitBadInput;
  }
  const CommandCode code = !o.instruction.empty() ? CommandCode::kInstruction
                           : o.start              ? CommandCode::kStart
                           : o.stop               ? CommandCode::kStop
                           : o.estop              ? CommandCode::kEstop
                                                  : CommandCode::kClearFaults;
  std::string error;
  firmware::Parameters params;
  if (!load_cli_parameters(o.config, {}, params, error)) {
    std::fprintf(stderr, "ahead command: %s\n", error.c_str());
    return kExitBadInput;
  }
  apply_dds_options(o.dds, params);
  firmware::dds::Client client;
  if (!client.open(params.dds, security_files(o.dds, "operator"), true, error)) {
    std::fprintf(stderr, "ahead command: %s\n", error.c_str());
    return kExitBadInput;
  }
  // A sequence number no earlier command of this controller is likely to have.
  std::mt19937 random(static_cast<uint32_t>(std::chrono::steady_clock::now().time_since_epoch().count() ^ getpid()));
  const uint32_t seq = 1 + random() % 0x7fffffffu;
  if (!client.send(seq, code, o.instruction, error)) {
    std::fprintf(stderr, "ahead command: %s\n", error.c_str());
    return kExitFailure;
  }
  install_stop_signals();
  const int64_t end = rt::monotonic_now_ns() + rt::s_to_ns(o.timeout_s);
  while (g_signal.load() == 0 && rt::monotonic_now_ns() < end) {
    for (const nlohmann::json& j : client.take(50'000'000)) {
      if (j["topic"] != "telemetry" || j["command_ack"]["seq"] != seq) continue;
      const int result = j["command_ack"]["result"];
      const std::string reason = j["command_ack"]["reason"];
      if (result == static_cast<int>(firmware::CommandResult::kAccepted)) {
        std::printf("%s %u: accepted at t = %.2f s (failsafe %s)\n",
                    firmware::command_code_name(static_cast<uint32_t>(code)), seq, j["t_s"].get<double>(),
                    j["failsafe"]["state"].get<std::string>().c_str());
        return kExitOk;
      }
      std::fprintf(stderr, "ahead command: %s %u %s\n", firmware::command_code_name(static_cast<uint32_t>(code)), seq,
                   reason.c_str());
      return kExitFailure;
    }
  }
  std::fprintf(
      stderr,
      "ahead command: no controller acknowledged %s %u within %.1f s on DDS domain %u (%u controllers seen, %u "
      "command readers matched)\n",
      firmware::command_code_name(static_cast<uint32_t>(code)), seq, o.timeout_s, params.dds.domain_id,
      client.controllers_matched(), client.command_readers_matched());
  return kExitNoController;
}

}  // namespace

void add_dds_commands(CLI::App& app, int& exit_code) {
  auto m = std::make_shared<MonitorCliOptions>();
  CLI::App* mon = app.add_subcommand(
      "monitor",
      "Watch a controller running with --dds: its telemetry as a live table (or JSON lines), and its latest "
      "plan and risk report. Exit 3 if no controller was heard");
  mon->add_flag("--json", m->json, "One JSON object per sample (topic: telemetry, plan, risk_report)");
  mon->add_option("--duration", m->duration_s, "Stop after this many seconds (default: until a signal)");
  mon->add_option("--count", m->count, "Stop after this many telemetry samples");
  mon->add_option("--wait", m->wait_s, "Say so when no controller was heard for this many seconds")
      ->capture_default_str();
  add_dds_options(mon, m->dds, false, "monitor");
  add_config_options(mon, m->config);
  mon->callback([m, &exit_code] { exit_code = run_monitor(*m); });

  auto c = std::make_shared<CommandCliOptions>();
  CLI::App* cmd =
      app.add_subcommand("command",
                         "Send one operator command to a controller running with --dds; exit 0 once its telemetry "
                         "acknowledges it as accepted, 1 when refused, 3 when no controller answered in time");
  cmd->add_option("--instruction", c->instruction, "A new instruction for the Brain (needs --dds-secure)");
  cmd->add_flag("--start", c->start, "Release a stop (needs --dds-secure)");
  cmd->add_flag("--stop", c->stop, "Hold the robot still until --start (needs --dds-secure)");
  cmd->add_flag("--estop", c->estop, "Emergency stop: SAFE_STOP, latched until --clear-faults");
  cmd->add_flag("--clear-faults", c->clear_faults,
                "Release SAFE_STOP and the operator's e-stop, clear the base's latched faults (needs --dds-secure)");
  cmd->add_option("--timeout", c->timeout_s, "Seconds to wait for the acknowledgement")->capture_default_str();
  add_dds_options(cmd, c->dds, false, "operator");
  add_config_options(cmd, c->config);
  cmd->callback([c, &exit_code] { exit_code = run_command(*c); });
  add_dds_keys_command(app, exit_code);
}

}  // namespace ahead::cli
