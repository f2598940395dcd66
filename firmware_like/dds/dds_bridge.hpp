// The controller on DDS (CycloneDDS's C API; docs/dds.md): topics, QoS, DDS Security, and
// the two sides. ControllerBridge runs in the controller on its own (non-RT) thread: it
// empties the loop's telemetry and decision rings into rt/ahead/telemetry, /plan and
// /risk_report, and hands every command it reads on rt/ahead/command, checked, to the
// loop's OperatorInbox. Client is `ahead monitor`'s and `ahead command`'s side.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "firmware_like/dds/dds_params.hpp"
#include "firmware_like/telemetry.hpp"

namespace ahead::firmware::dds {

inline constexpr const char* kTelemetryTopic = "rt/ahead/telemetry";
inline constexpr const char* kPlanTopic = "rt/ahead/plan";
inline constexpr const char* kRiskReportTopic = "rt/ahead/risk_report";
inline constexpr const char* kCommandTopic = "rt/ahead/command";

// DDS Security as `ahead dds-keys --out DIR` lays it out: DIR/identity_ca.pem,
// DIR/permissions_ca.pem, DIR/governance.p7s and per identity DIR/NAME/{cert.pem,
// key.pem, permissions.p7s}. dir empty: no security.
struct SecurityFiles {
  std::string dir;
  std::string identity;  // controller, operator or monitor (or another that dds-keys made)
  bool enabled() const { return !dir.empty(); }
};
// false (and which file, and why) when a file is missing or unreadable. Signatures and
// validity are CycloneDDS's to check, when the participant is created (Participant::open
// puts its reason in the error).
bool check_security_files(const SecurityFiles& files, std::string& error);

// The CycloneDDS configuration (XML) for these settings: interface, multicast, peers.
std::string cyclone_config_xml(const DdsParams& params);

// One participant and its topics (RAII). open() creates the domain with the params'
// configuration (or joins it, in a process that has it already) and, with security, the
// participant with the authentication, access-control and crypto plugins.
class Participant {
 public:
  Participant() = default;
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  bool open(const DdsParams& params, const SecurityFiles& security, std::string& error);
  void close();
  int32_t handle() const { return participant_; }
  // One of the k*Topic names, created when first asked for; -1 (and why) when refused.
  int32_t topic(const char* name, std::string& error);
  // A reader or writer of the topic with the QoS make_qos() returns (a dds_qos_t*).
  int32_t endpoint(bool writer, const char* topic_name, void* (*make_qos)(), std::string& error);
  uint32_t domain_id() const { return domain_id_; }

 private:
  int32_t participant_ = 0;
  int32_t telemetry_ = 0, plan_ = 0, risk_ = 0, command_ = 0;
  uint32_t domain_id_ = 0;
};

struct BridgeCounts {
  uint64_t telemetry_written = 0;
  uint64_t decisions_written = 0;
  uint64_t commands_received = 0;
  uint64_t commands_refused = 0;  // by the reader's check (counted by the loop as well)
  uint64_t inbox_full = 0;        // commands lost because the loop had not taken the earlier ones
  uint64_t write_errors = 0;
};

class ControllerBridge {
 public:
  ControllerBridge() = default;
  ~ControllerBridge() { stop(); }
  ControllerBridge(const ControllerBridge&) = delete;
  ControllerBridge& operator=(const ControllerBridge&) = delete;
  // Set-up: the participant, writers and the command reader, then the thread. Says once
  // (spdlog) what it accepts: every command with security, only e-stop without.
  bool start(const DdsParams& params, const SecurityFiles& security, TelemetryRing& telemetry, DecisionRing& decisions,
             OperatorInbox& inbox, std::string& error);
  void stop();  // drains what is left, joins; idempotent
  BridgeCounts counts() const;
  bool secure() const { return secure_; }

 private:
  void run() noexcept;
  void take_commands();
  void write_rings();

  Participant participant_;
  int32_t telemetry_writer_ = 0, plan_writer_ = 0, risk_writer_ = 0, command_reader_ = 0, waitset_ = 0;
  TelemetryRing* telemetry_ = nullptr;
  DecisionRing* decisions_ = nullptr;
  OperatorInbox* inbox_ = nullptr;
  bool secure_ = false;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<uint64_t> telemetry_written_{0}, decisions_written_{0}, commands_received_{0}, commands_refused_{0},
      inbox_full_{0}, write_errors_{0};
  DecisionRecord decision_;  // the thread's (large)
};

// `ahead monitor` / `ahead command`: readers of the controller's topics and, for a
// commander, a command writer.
class Client {
 public:
  ~Client();
  bool open(const DdsParams& params, const SecurityFiles& security, bool command_writer, std::string& error);
  // Waits up to timeout_ns for samples; returns what arrived, each as JSON with its
  // "topic" ("telemetry", "plan", "risk_report").
  std::vector<nlohmann::json> take(int64_t timeout_ns);
  // A command as `ahead command` sends it (domain_id: the client's own).
  bool send(uint32_t seq, CommandCode code, std::string_view text, std::string& error) {
    return send_raw(seq, static_cast<uint8_t>(code), participant_.domain_id(), text, error);
  }
  // Any sample, including malformed ones (tests).
  bool send_raw(uint32_t seq, uint8_t code, uint32_t domain_id, std::string_view text, std::string& error);
  // Controllers whose telemetry this client's reader has matched.
  uint32_t controllers_matched() const;
  // Readers of commands this client's writer has matched (a controller that may read them).
  uint32_t command_readers_matched() const;

 private:
  Participant participant_;
  int32_t telemetry_reader_ = 0, plan_reader_ = 0, risk_reader_ = 0, command_writer_ = 0, waitset_ = 0;
};

// The samples as JSON (the monitor's lines).
nlohmann::json telemetry_json(const void* telemetry_sample);
nlohmann::json plan_json(const void* plan_sample);
nlohmann::json risk_report_json(const void* risk_report_sample);

}  // namespace ahead::firmware::dds
