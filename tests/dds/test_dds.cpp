// The controller on DDS, in one process (the bridge and a client on a loopback-only
// configuration, a domain per test so that parallel tests do not see each other) and
// across processes (`ahead episode --real-time --dds`, `ahead monitor`, `ahead command`).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "firmware_like/dds/dds_bridge.hpp"
#include "firmware_like/sim_episode.hpp"
#include "firmware_like/telemetry.hpp"
#include "tests/support/alloc_counter.hpp"
#include "tests/support/builtin_scenario.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/dds_domains.hpp"
#include "tests/support/process.hpp"

namespace ahead::firmware::dds {
namespace {

using namespace std::chrono_literals;
namespace domain = test::dds_domain;

// Loopback only, unicast discovery to 127.0.0.1; a domain of its own per test.
DdsParams loopback(uint32_t domain) {
  DdsParams p;
  p.domain_id = domain;
  p.interface = "lo";
  p.multicast = false;
  p.peers = "127.0.0.1";
  return p;
}
std::string loopback_flags(uint32_t domain) {
  return "--domain " + std::to_string(domain) +
         " --set dds.interface=lo --set dds.multicast=false --set dds.peers=127.0.0.1";
}

struct Rings {
  TelemetryRing telemetry;
  DecisionRing decisions;
  OperatorInbox inbox;
};

// Pops the inbox until n commands arrived or the time is up.
std::vector<OperatorCommand> wait_for_commands(OperatorInbox& inbox, size_t n, std::chrono::milliseconds timeout) {
  std::vector<OperatorCommand> out;
  const auto end = std::chrono::steady_clock::now() + timeout;
  auto command = std::make_unique<OperatorCommand>();
  while (out.size() < n && std::chrono::steady_clock::now() < end) {
    if (inbox.try_pop(*command))
      out.push_back(*command);
    else
      std::this_thread::sleep_for(2ms);
  }
  return out;
}

bool wait_matched(const Client& c, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (c.command_readers_matched() == 0 && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(5ms);
  return c.command_readers_matched() > 0;
}

TEST(DdsConfig, LoopbackXmlNamesTheInterfaceTurnsMulticastOffAndListsThePeers) {
  DdsParams p = loopback(3);
  p.peers = "127.0.0.1, 10.0.0.2";
  const std::string xml = cyclone_config_xml(p);
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/><Peer address=\"10.0.0.2\"/>"), std::string::npos) << xml;
  p.interface = "127.0.0.1";
  EXPECT_NE(cyclone_config_xml(p).find("<NetworkInterface address=\"127.0.0.1\"/>"), std::string::npos);
}

TEST(DdsBridge, TelemetryReachesAClientWithItsFields) {
  auto rings = std::make_unique<Rings>();
  ControllerBridge bridge;
  std::string error;
  ASSERT_TRUE(
      bridge.start(loopback(domain::kTelemetryFields), {}, rings->telemetry, rings->decisions, rings->inbox, error))
      << error;
  Client client;
  ASSERT_TRUE(client.open(loopback(domain::kTelemetryFields), {}, false, error)) << error;
  TelemetryRecord r;
  r.tick = 12;
  r.stamp_ns = 600'000'000;
  r.odometry.pose.x_m = 1.5;
  r.failsafe_state = FailsafeState::kDegraded;
  r.failsafe_transitions = 1;
  r.last_transition.reason = FailsafeReason::kCameraStale;
  r.stage_count = 2;
  r.stage_names = {"sense", "agent"};
  r.stage_last_ns = {1000, -1};
  r.stage_worst_ns = {2000, 3000};
  r.last_command_seq = 5;
  r.last_command_code = 4;
  r.last_command_result = CommandResult::kAccepted;
  std::vector<nlohmann::json> got;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (got.empty() && std::chrono::steady_clock::now() < end) {
    ASSERT_TRUE(rings->telemetry.try_push(r) || rings->telemetry.size() > 0);
    for (nlohmann::json& j : client.take(100'000'000))
      if (j["topic"] == "telemetry") got.push_back(std::move(j));
  }
  ASSERT_FALSE(got.empty()) << "no telemetry within 10 s";
  const nlohmann::json& t = got.front();
  EXPECT_EQ(t["tick"], 12);
  EXPECT_DOUBLE_EQ(t["t_s"].get<double>(), 0.6);
  EXPECT_DOUBLE_EQ(t["pose"][0].get<double>(), 1.5);
  EXPECT_EQ(t["failsafe"]["state"], "DEGRADED");
  EXPECT_EQ(t["failsafe"]["reason"], "camera_stale");
  ASSERT_EQ(t["stages"].size(), 2u);
  EXPECT_EQ(t["stages"][1]["name"], "agent");
  EXPECT_TRUE(t["stages"][1]["last_us"].is_null());
  EXPECT_DOUBLE_EQ(t["stages"][1]["worst_us"].get<double>(), 3.0);
  EXPECT_EQ(t["command_ack"]["seq"], 5);
  EXPECT_EQ(t["command_ack"]["command"], "estop");
  EXPECT_EQ(t["secure"], false);
  EXPECT_EQ(client.controllers_matched(), 1u);
}

TEST(DdsBridge, ACommandWrittenBeforeTheControllerStartedStillReachesIt) {
  Client client;
  std::string error;
  ASSERT_TRUE(client.open(loopback(domain::kCommandBeforeStart), {}, true, error)) << error;
  ASSERT_TRUE(client.send(31, CommandCode::kEstop, "", error)) << error;
  std::this_thread::sleep_for(300ms);  // written, and nobody there to read it
  auto rings = std::make_unique<Rings>();
  ControllerBridge bridge;
  ASSERT_TRUE(
      bridge.start(loopback(domain::kCommandBeforeStart), {}, rings->telemetry, rings->decisions, rings->inbox, error))
      << error;
  const std::vector<OperatorCommand> got = wait_for_commands(rings->inbox, 1, 10s);
  ASSERT_EQ(got.size(), 1u) << "transient-local: the late reader gets the sample";
  EXPECT_EQ(got[0].seq, 31u);
  EXPECT_EQ(got[0].code, static_cast<uint8_t>(CommandCode::kEstop));
  EXPECT_EQ(got[0].verdict, CommandResult::kAccepted);
}

TEST(DdsBridge, MalformedAndUnauthorisedCommandsArriveRefusedWithTheirReasonAndAreCounted) {
  auto rings = std::make_unique<Rings>();
  ControllerBridge bridge;
  std::string error;
  ASSERT_TRUE(
      bridge.start(loopback(domain::kMalformedCommands), {}, rings->telemetry, rings->decisions, rings->inbox, error))
      << error;
  Client client;
  ASSERT_TRUE(client.open(loopback(domain::kMalformedCommands), {}, true, error)) << error;
  ASSERT_TRUE(wait_matched(client, 10s));
  // Keep-last 1 per writer: wait for each before the next.
  constexpr uint32_t kOwn = domain::kMalformedCommands;
  struct Case {
    uint8_t code;
    uint32_t domain;
    std::string text;
    CommandResult expected;
  };
  const std::vector<Case> cases = {
      {9, kOwn, "", CommandResult::kMalformed},
      {static_cast<uint8_t>(CommandCode::kInstruction), kOwn, std::string(5000, 'x'), CommandResult::kTooLong},
      {static_cast<uint8_t>(CommandCode::kEstop), kOwn + 1, "", CommandResult::kWrongDomain},
      {static_cast<uint8_t>(CommandCode::kStart), kOwn, "", CommandResult::kInsecure},
      {static_cast<uint8_t>(CommandCode::kInstruction), kOwn, "go", CommandResult::kInsecure},
      {static_cast<uint8_t>(CommandCode::kEstop), kOwn, "", CommandResult::kAccepted},
  };
  uint32_t seq = 100;
  for (const Case& c : cases) {
    ASSERT_TRUE(client.send_raw(++seq, c.code, c.domain, c.text, error)) << error;
    const std::vector<OperatorCommand> got = wait_for_commands(rings->inbox, 1, 10s);
    ASSERT_EQ(got.size(), 1u) << "seq " << seq;
    EXPECT_EQ(got[0].seq, seq);
    EXPECT_EQ(got[0].verdict, c.expected) << "seq " << seq << ": " << command_result_name(got[0].verdict);
  }
  // Past CycloneDDS's MaxSampleSize (64 KiB, our configuration): dropped by DDS, never
  // allocated on the bridge's side.
  const bool written =
      client.send_raw(++seq, static_cast<uint8_t>(CommandCode::kInstruction), kOwn, std::string(100'000, 'y'), error);
  EXPECT_EQ(wait_for_commands(rings->inbox, 1, 1s).size(), 0u) << "written: " << written << " " << error;
  const BridgeCounts counts = bridge.counts();
  EXPECT_EQ(counts.commands_received, cases.size());
  EXPECT_EQ(counts.commands_refused, cases.size() - 1);
  EXPECT_EQ(counts.inbox_full, 0u);
}

// Commands from two operators at once: the type has no key, so they are one instance;
// the controller's reader keeps enough of its history that neither is lost.
TEST(DdsBridge, CommandsFromTwoWritersAtOnceBothArrive) {
  auto rings = std::make_unique<Rings>();
  ControllerBridge bridge;
  std::string error;
  ASSERT_TRUE(bridge.start(loopback(domain::kTwoWriters), {}, rings->telemetry, rings->decisions, rings->inbox, error))
      << error;
  Client a, b;
  ASSERT_TRUE(a.open(loopback(domain::kTwoWriters), {}, true, error)) << error;
  ASSERT_TRUE(b.open(loopback(domain::kTwoWriters), {}, true, error)) << error;
  ASSERT_TRUE(wait_matched(a, 10s) && wait_matched(b, 10s));
  ASSERT_TRUE(a.send(1, CommandCode::kEstop, "", error)) << error;
  ASSERT_TRUE(b.send(2, CommandCode::kStart, "", error)) << error;  // right after: refused (no security), but seen
  std::vector<OperatorCommand> got = wait_for_commands(rings->inbox, 2, 10s);
  ASSERT_EQ(got.size(), 2u) << "the e-stop was not replaced by the second command";
  std::sort(got.begin(), got.end(), [](const OperatorCommand& x, const OperatorCommand& y) { return x.seq < y.seq; });
  EXPECT_EQ(got[0].verdict, CommandResult::kAccepted);
  EXPECT_EQ(got[1].verdict, CommandResult::kInsecure);
}

// The loop in lockstep with the bridge and a client sending commands: the e-stop takes
// effect in the tick that takes it from the inbox, and the loop thread allocates nothing.
TEST(DdsLoop, EstopStopsTheRobotAtTheNextTickAndTheLoopAllocatesNothing) {
  auto rings = std::make_unique<Rings>();
  ControllerBridge bridge;
  std::string error;
  ASSERT_TRUE(bridge.start(loopback(domain::kLoopEstop), {}, rings->telemetry, rings->decisions, rings->inbox, error))
      << error;
  Client client;
  ASSERT_TRUE(client.open(loopback(domain::kLoopEstop), {}, true, error)) << error;
  ASSERT_TRUE(wait_matched(client, 10s));
  // Lockstep: the test sends, waits until the bridge handed the command over (the inbox
  // holds it), then steps one tick.
  OperatorLink link{&rings->telemetry, &rings->decisions, &rings->inbox, 100'000'000, false};
  EpisodeOptions options;
  options.agent = "ahead";
  options.operator_link = &link;
  SimEpisode run;
  ASSERT_TRUE(run.setup(test::builtin_scenario("circle_crossing"), options, &error)) << error;
  ASSERT_TRUE(run.start());
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(run.step());
  const bool counting = test::allocation_counting_supported();
  if (counting) test::start_counting_heap_ops();
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(run.step());  // telemetry flows out meanwhile
  // The client is the test's, on this thread: not counted.
  test::HeapOps before{};
  if (counting) before = test::stop_counting_heap_ops();
  ASSERT_TRUE(client.send(7, CommandCode::kEstop, "", error)) << error;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (rings->inbox.size() == 0 && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(1ms);
  ASSERT_EQ(rings->inbox.size(), 1u);
  ASSERT_EQ(run.failsafe_state(), FailsafeState::kNominal);
  if (counting) test::start_counting_heap_ops();
  ASSERT_TRUE(run.step());
  EXPECT_EQ(run.failsafe_state(), FailsafeState::kSafeStop) << "the first tick after the command arrived";
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(run.step());
  test::HeapOps middle{};
  if (counting) middle = test::stop_counting_heap_ops();
  // Malformed commands while the loop runs: refused, counted, nothing changes.
  ASSERT_TRUE(client.send_raw(8, 9, domain::kLoopEstop, "", error)) << error;
  const auto refused_by = std::chrono::steady_clock::now() + 10s;
  while (bridge.counts().commands_refused < 1 && std::chrono::steady_clock::now() < refused_by)
    std::this_thread::sleep_for(1ms);
  ASSERT_TRUE(client.send_raw(9, static_cast<uint8_t>(CommandCode::kInstruction), domain::kLoopEstop,
                              std::string(5000, 'x'), error))
      << error;
  while (bridge.counts().commands_refused < 2 && std::chrono::steady_clock::now() < refused_by)
    std::this_thread::sleep_for(1ms);
  EXPECT_EQ(bridge.counts().commands_refused, 2u);
  if (counting) test::start_counting_heap_ops();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(run.step());
  if (counting) {
    const test::HeapOps after = test::stop_counting_heap_ops();
    EXPECT_EQ(before.allocations + middle.allocations + after.allocations, 0u);
    EXPECT_EQ(before.frees + middle.frees + after.frees, 0u);
  }
  EXPECT_EQ(run.failsafe_state(), FailsafeState::kSafeStop) << "refused commands changed nothing";
  const EpisodeOutcome out = run.finish();
  ASSERT_EQ(out.failsafe.transitions, 1u);
  EXPECT_EQ(out.failsafe.log[0].reason, FailsafeReason::kOperatorEstop);
  EXPECT_EQ(out.final_command.linear_mps, 0.0);
  // The acknowledgement reached the client.
  bool acked = false;
  const auto ack_end = std::chrono::steady_clock::now() + 5s;
  while (!acked && std::chrono::steady_clock::now() < ack_end) {
    for (const nlohmann::json& j : client.take(100'000'000))
      acked = acked || (j["topic"] == "telemetry" && j["command_ack"]["seq"] == 9 && j["commands_rejected"] == 2 &&
                        j["commands_accepted"] == 1);
  }
  EXPECT_TRUE(acked) << "the last refusal acknowledged, the counts in the telemetry";
}

// ---- DDS Security ----

// `ahead dds-keys` into a fresh folder (once per test process).
const std::filesystem::path& keys() {
  // Never destroyed: the exit handler that removes the folder still reads it.
  static const std::filesystem::path* dir = [] {
    auto* d = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                        ("ahead_dds_keys_" + std::to_string(::getpid())));
    std::filesystem::remove_all(*d);
    const test::CliRun r = test::run_cli("dds-keys --out " + d->string());
    EXPECT_EQ(r.exit_code, 0) << r.output;
    std::atexit([] { std::filesystem::remove_all(keys()); });
    return d;
  }();
  return *dir;
}
SecurityFiles identity(const std::string& name) { return {keys().string(), name}; }

TEST(DdsSecurity, KeysHaveTheLayoutTheControllerReadsAndAreNotOverwrittenByAccident) {
  for (const char* id : {"controller", "operator", "monitor"}) {
    std::string error;
    EXPECT_TRUE(check_security_files(identity(id), error)) << error;
    const std::string permissions = test::read_text(keys() / id / "permissions.xml");
    EXPECT_NE(permissions.find(std::string("<subject_name>CN=") + id + ",O=AHead</subject_name>"), std::string::npos);
  }
  EXPECT_NE(test::read_text(keys() / "operator" / "permissions.xml").find("<publish><topics><topic>rt/ahead/command"),
            std::string::npos);
  EXPECT_EQ(test::read_text(keys() / "monitor" / "permissions.xml").find("<publish>"), std::string::npos);
  const test::CliRun again = test::run_cli("dds-keys --out " + keys().string());
  EXPECT_EQ(again.exit_code, 2) << again.output;
  EXPECT_NE(again.output.find("holds keys already"), std::string::npos) << again.output;
  std::string error;
  EXPECT_FALSE(check_security_files({keys().string(), "nobody"}, error));
  EXPECT_NE(error.find("nobody/cert.pem"), std::string::npos) << error;
}

TEST(DdsSecurity, TamperedOrExpiredDocumentsAreAClearErrorAtStartUp) {
  const std::filesystem::path dir = test::fresh_test_dir();
  std::filesystem::copy(keys(), dir / "keys", std::filesystem::copy_options::recursive);
  // One byte of the signed permissions changed.
  const std::filesystem::path p7s = dir / "keys" / "controller" / "permissions.p7s";
  std::string text = test::read_text(p7s);
  const size_t at = text.find("<grant name=\"controller\">");
  ASSERT_NE(at, std::string::npos);
  text[at + 14] = 'X';
  std::ofstream(p7s) << text;
  auto rings = std::make_unique<Rings>();
  ControllerBridge bridge;
  std::string error;
  EXPECT_FALSE(bridge.start(loopback(domain::kBadDocuments), {(dir / "keys").string(), "controller"}, rings->telemetry,
                            rings->decisions, rings->inbox, error));
  EXPECT_NE(error.find("DDS Security refused the participant"), std::string::npos) << error;
  EXPECT_NE(error.find("PKCS7"), std::string::npos) << error;
  // Permissions that expired.
  const test::CliRun expired = test::run_cli("dds-keys --out " + (dir / "expired").string() +
                                             " --identities operator --valid-from 2020-01-01T00:00:00 --valid-until "
                                             "2021-01-01T00:00:00");
  ASSERT_EQ(expired.exit_code, 0) << expired.output;
  Client client;
  EXPECT_FALSE(client.open(loopback(domain::kBadDocuments), {(dir / "expired").string(), "operator"}, true, error));
  EXPECT_NE(error.find("validity period expired"), std::string::npos) << error;
  // Permissions not valid yet.
  const test::CliRun future = test::run_cli("dds-keys --out " + (dir / "future").string() +
                                            " --identities operator --valid-from 2090-01-01T00:00:00 --valid-until "
                                            "2091-01-01T00:00:00");
  ASSERT_EQ(future.exit_code, 0) << future.output;
  EXPECT_FALSE(client.open(loopback(domain::kBadDocuments), {(dir / "future").string(), "operator"}, true, error));
  EXPECT_NE(error.find("has not started yet"), std::string::npos) << error;
  // A tampered governance document.
  const std::filesystem::path governance = dir / "keys" / "governance.p7s";
  std::string g = test::read_text(governance);
  const size_t rule = g.find("<enable_read_access_control>true");
  ASSERT_NE(rule, std::string::npos);
  g.replace(rule + 28, 4, "fals");
  std::ofstream(governance) << g;
  EXPECT_FALSE(client.open(loopback(domain::kBadDocuments), {(dir / "keys").string(), "operator"}, true, error));
  EXPECT_NE(error.find("DDS Security refused the participant"), std::string::npos) << error;
  EXPECT_NE(error.find("PKCS7"), std::string::npos) << error;
  // From the command line: exit 2 naming the folder and the reason; nothing runs.
  const test::CliRun run = test::run_cli("command --estop --dds-secure " + (dir / "expired").string() + " " +
                                         loopback_flags(domain::kBadDocuments));
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("validity period expired"), std::string::npos) << run.output;
  std::filesystem::remove_all(dir);
}

// ---- across processes ----

std::string ahead() { return AHEAD_CLI; }

struct Controller {
  pid_t pid = -1;
  std::string log;
  ~Controller() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      test::wait_exit(pid, 5s);
    }
  }
  int stop() {
    kill(pid, SIGINT);
    const int rc = test::wait_exit(pid, 20s);
    pid = -1;
    return rc;
  }
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::string word;
  for (char c : s) {
    if (c == ' ') {
      if (!word.empty()) out.push_back(word);
      word.clear();
    } else {
      word += c;
    }
  }
  if (!word.empty()) out.push_back(word);
  return out;
}

void start_controller(Controller& c, uint32_t domain, const std::string& extra, const std::filesystem::path& dir) {
  std::vector<std::string> args = {ahead(),   "episode", "--scenario",  "circle_crossing",
                                   "--agent", "ahead",   "--real-time", "--priority",
                                   "0",       "--dds",   "--json",      (dir / "episode.json").string()};
  for (const std::string& a : split(loopback_flags(domain) + " " + extra)) args.push_back(a);
  c.log = (dir / "controller.log").string();
  c.pid = test::spawn(args, c.log);
}

std::vector<nlohmann::json> json_lines(const std::string& text, const std::string& topic) {
  std::vector<nlohmann::json> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '{') continue;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded() && j["topic"] == topic) out.push_back(std::move(j));
  }
  return out;
}

TEST(DdsProcesses, MonitorReceivesTelemetryAtTenHertzAndACommandedEstopEndsInSafeStop) {
  const std::filesystem::path dir = test::fresh_test_dir();
  Controller controller;
  start_controller(controller, domain::kMonitorAndEstop, "", dir);
  const test::CliRun monitor =
      test::run_cli("monitor --json --count 20 --duration 30 " + loopback_flags(domain::kMonitorAndEstop));
  ASSERT_EQ(monitor.exit_code, 0) << monitor.output << test::read_text(controller.log);
  const std::vector<nlohmann::json> telemetry = json_lines(monitor.output, "telemetry");
  ASSERT_EQ(telemetry.size(), 20u);
  // Each sample 0.1 s after the one before on the controller's clock, but for a few the
  // best-effort topic or a slow monitor may miss (then 0.2 s, 0.3 s...).
  int at_period = 0;
  for (size_t i = 1; i < telemetry.size(); ++i) {
    const double gap_s = telemetry[i]["t_s"].get<double>() - telemetry[i - 1]["t_s"].get<double>();
    EXPECT_NEAR(gap_s / 0.1, std::round(gap_s / 0.1), 1e-6) << "a whole number of 100 ms periods";
    at_period += std::abs(gap_s - 0.1) < 1e-6;
  }
  EXPECT_GE(at_period, 15) << "of 19 intervals, 10 Hz";
  const std::vector<nlohmann::json> plans = json_lines(monitor.output, "plan");
  ASSERT_GE(plans.size(), 1u) << "the latest plan (transient-local)";
  EXPECT_NE(plans.back()["brain_reason"].get<std::string>().find("the most progress along the route"),
            std::string::npos)
      << plans.back().dump();
  EXPECT_GE(json_lines(monitor.output, "risk_report").size(), 1u);

  // Without DDS Security: start is refused with its reason, estop accepted.
  const test::CliRun start = test::run_cli("command --start " + loopback_flags(domain::kMonitorAndEstop));
  EXPECT_EQ(start.exit_code, 1) << start.output;
  EXPECT_NE(start.output.find("only estop is accepted without DDS Security"), std::string::npos) << start.output;
  const test::CliRun estop = test::run_cli("command --estop " + loopback_flags(domain::kMonitorAndEstop));
  EXPECT_EQ(estop.exit_code, 0) << estop.output;
  EXPECT_NE(estop.output.find("accepted"), std::string::npos) << estop.output;
  EXPECT_NE(estop.output.find("SAFE_STOP"), std::string::npos) << estop.output;
  EXPECT_EQ(controller.stop(), 128 + SIGINT) << test::read_text(controller.log);
  const std::string log = test::read_text(controller.log);
  EXPECT_NE(log.find("only estop commands are accepted"), std::string::npos) << log;
  const nlohmann::json episode = nlohmann::json::parse(test::read_text(dir / "episode.json"));
  bool estop_seen = false;
  for (const auto& t : episode["failsafe"]) estop_seen = estop_seen || t["reason"] == "operator_estop";
  EXPECT_TRUE(estop_seen) << episode["failsafe"].dump();
  std::filesystem::remove_all(dir);
}

// DDS Security across processes (CycloneDDS gives all participants of one process's
// domain the same security configuration: one identity per process).
TEST(DdsProcesses, ASecureControllerTakesInstructionsFromItsOperatorOnly) {
  const std::filesystem::path dir = test::fresh_test_dir();
  Controller controller;
  const std::string secure = " --dds-secure " + keys().string();
  start_controller(controller, domain::kSecureProcesses, "--hold-until-start" + secure, dir);
  const test::CliRun monitor =
      test::run_cli("monitor --json --count 3 --duration 30" + secure + " " + loopback_flags(domain::kSecureProcesses));
  ASSERT_EQ(monitor.exit_code, 0) << monitor.output << test::read_text(controller.log);
  const std::vector<nlohmann::json> telemetry = json_lines(monitor.output, "telemetry");
  ASSERT_FALSE(telemetry.empty());
  EXPECT_EQ(telemetry.back()["secure"], true);
  EXPECT_EQ(telemetry.back()["failsafe"]["operator_hold"], true) << "--hold-until-start";
  const test::CliRun instruction = test::run_cli("command --instruction 'wait by the door'" + secure + " " +
                                                 loopback_flags(domain::kSecureProcesses));
  EXPECT_EQ(instruction.exit_code, 0) << instruction.output;
  const test::CliRun start = test::run_cli("command --start" + secure + " " + loopback_flags(domain::kSecureProcesses));
  EXPECT_EQ(start.exit_code, 0) << start.output;
  // Authenticated but not permitted to publish commands: refused before anything is sent.
  const test::CliRun as_monitor =
      test::run_cli("command --stop --identity monitor" + secure + " " + loopback_flags(domain::kSecureProcesses));
  EXPECT_EQ(as_monitor.exit_code, 2) << as_monitor.output;
  EXPECT_NE(as_monitor.output.find("identity monitor"), std::string::npos) << as_monitor.output;
  EXPECT_NE(as_monitor.output.find("Not Allowed By Security"), std::string::npos) << as_monitor.output;
  const test::CliRun stranger =
      test::run_cli("command --estop --timeout 2 " + loopback_flags(domain::kSecureProcesses));
  EXPECT_EQ(stranger.exit_code, 3) << "an unauthenticated e-stop is never matched: " << stranger.output;
  EXPECT_EQ(controller.stop(), 128 + SIGINT);
  const std::string log = test::read_text(controller.log);
  EXPECT_NE(log.find("DDS Security on (identity controller)"), std::string::npos) << log;
  EXPECT_NE(log.find("2 commands received, 0 refused"), std::string::npos) << log;
  std::filesystem::remove_all(dir);
}

// A command written before the controller started reaches it (transient local), across
// processes: `ahead command` waits, the controller starts, takes it and acknowledges it.
TEST(DdsProcesses, AnEstopSentBeforeTheControllerStartedStopsItOnceItRuns) {
  const std::filesystem::path dir = test::fresh_test_dir();
  std::vector<std::string> args = {ahead(), "command", "--estop", "--timeout", "30"};
  for (const std::string& a : split(loopback_flags(domain::kCommandBeforeControllerProcess))) args.push_back(a);
  const pid_t command = test::spawn(args, (dir / "command.log").string());
  std::this_thread::sleep_for(1s);  // written, nobody there yet
  Controller controller;
  start_controller(controller, domain::kCommandBeforeControllerProcess, "", dir);
  EXPECT_EQ(test::wait_exit(command, 40s), 0)
      << test::read_text(dir / "command.log") << test::read_text(controller.log);
  EXPECT_NE(test::read_text(dir / "command.log").find("accepted"), std::string::npos);
  EXPECT_EQ(controller.stop(), 128 + SIGINT) << test::read_text(controller.log);
  const nlohmann::json episode = nlohmann::json::parse(test::read_text(dir / "episode.json"));
  ASSERT_FALSE(episode["failsafe"].empty());
  EXPECT_EQ(episode["failsafe"][0]["reason"], "operator_estop");
  EXPECT_LT(episode["failsafe"][0]["t_s"].get<double>(), 2.0) << "taken at start-up";
  std::filesystem::remove_all(dir);
}

TEST(DdsProcesses, CommandExitsThreeWhenNoControllerAnswersAndMonitorSaysNoneIsSeen) {
  const auto t0 = std::chrono::steady_clock::now();
  const test::CliRun command = test::run_cli("command --estop --timeout 1.5 " + loopback_flags(domain::kNoController));
  EXPECT_EQ(command.exit_code, 3) << command.output;
  EXPECT_NE(command.output.find("no controller acknowledged"), std::string::npos) << command.output;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 10s);
  const test::CliRun monitor = test::run_cli("monitor --duration 2 --wait 1 " + loopback_flags(domain::kNoController));
  EXPECT_EQ(monitor.exit_code, 3) << monitor.output;
  EXPECT_NE(monitor.output.find("no controller seen on DDS domain " + std::to_string(domain::kNoController)),
            std::string::npos)
      << monitor.output;
  EXPECT_EQ(
      test::run_cli("episode --scenario circle_crossing --dds " + loopback_flags(domain::kNoController)).exit_code, 2)
      << "--dds needs --real-time";
  const test::CliRun without = test::run_cli("episode --scenario circle_crossing --real-time --dds-secure /tmp");
  EXPECT_EQ(without.exit_code, 2) << without.output;
  EXPECT_NE(without.output.find("--dds-secure needs --dds"), std::string::npos) << without.output;
}

}  // namespace
}  // namespace ahead::firmware::dds
