// `ahead robot` and `ahead base-emulator` as two processes over UDP on 127.0.0.1, as a
// user runs them: a drive to the goal, kill -9 of either side, a flood of corrupt frames,
// 20 % frame loss, and the bad-input paths. Timing bounds are the issue's: the base is
// stopped within its 500 ms watchdog plus the ramp; a lost base is SAFE_STOP within
// 300 ms plus one 50 ms period of its last state frame.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "hal/agilex_protocol.hpp"
#include "hal/can_udp.hpp"
#include "hal/candump_log.hpp"
#include "tests/support/cli_runner.hpp"
#include "tests/support/dds_domains.hpp"
#include "tests/support/process.hpp"

namespace ahead::test {
namespace {

using namespace std::chrono_literals;
namespace agilex = hal::agilex;

// A UDP port nobody uses now (bound and released; the race with other programs is harmless here).
uint16_t free_udp_port() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t n = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  close(fd);
  return ntohs(a.sin_port);
}

std::vector<nlohmann::json> read_jsonl(const std::filesystem::path& path) {
  std::vector<nlohmann::json> out;
  std::istringstream in(read_text(path));
  std::string line;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded()) out.push_back(j);
  }
  return out;
}

// The emulator's events of a kind, in order.
std::vector<nlohmann::json> events(const std::vector<nlohmann::json>& log, const std::string& kind) {
  std::vector<nlohmann::json> out;
  for (const nlohmann::json& e : log) {
    if (e.value("event", "") == kind) out.push_back(e);
  }
  return out;
}

// Waits until the emulator's log has a status line whose speed passes min_mmps.
bool wait_until_moving(const std::filesystem::path& log, int min_mmps, std::chrono::seconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    for (const nlohmann::json& e : events(read_jsonl(log), "status")) {
      if (e.value("linear_mmps", 0) >= min_mmps) return true;
    }
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

class RobotProcesses : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("ahead_robot_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    host_port_ = free_udp_port();
    do {
      base_port_ = free_udp_port();
    } while (base_port_ == host_port_);
  }
  void TearDown() override {
    for (pid_t pid : {robot_, emulator_}) {
      if (pid > 0 && wait_exit(pid, 0ms) < 0) {
        kill(pid, SIGKILL);
        (void)wait_exit(pid, 5s);
      }
    }
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }
  std::string host_spec() const {
    return "udp:" + std::to_string(host_port_) + ":127.0.0.1:" + std::to_string(base_port_);
  }
  std::string base_spec() const {
    return "udp:" + std::to_string(base_port_) + ":127.0.0.1:" + std::to_string(host_port_);
  }
  void start_emulator(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {AHEAD_CLI, "base-emulator", "--can", base_spec(), "--log", path("emulator.jsonl")};
    args.insert(args.end(), extra.begin(), extra.end());
    emulator_ = spawn(args, path("emulator.out"));
    ASSERT_GT(emulator_, 0);
    // Its log starts once its bus is open: from then on nothing sent to it is lost.
    const auto end = std::chrono::steady_clock::now() + 10s;
    while (events(read_jsonl(path("emulator.jsonl")), "start").empty() && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(10ms);
    ASSERT_FALSE(events(read_jsonl(path("emulator.jsonl")), "start").empty()) << outputs();
  }
  void start_robot(const std::string& scenario, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {AHEAD_CLI,    "robot",  "--can",  host_spec(),
                                     "--scenario", scenario, "--json", path("robot.json")};
    args.insert(args.end(), extra.begin(), extra.end());
    robot_ = spawn(args, path("robot.out"));
    ASSERT_GT(robot_, 0);
  }
  // Ends the emulator (SIGTERM: it writes its exit line) and returns its log.
  std::vector<nlohmann::json> stop_emulator() {
    kill(emulator_, SIGTERM);
    EXPECT_EQ(wait_exit(emulator_, 5s), 0) << read_text(path("emulator.out"));
    emulator_ = -1;
    return read_jsonl(path("emulator.jsonl"));
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string outputs() const {
    return "robot:\n" + read_text(path("robot.out")) + "\nemulator:\n" + read_text(path("emulator.out"));
  }

  std::filesystem::path dir_;
  uint16_t host_port_ = 0, base_port_ = 0;
  pid_t robot_ = -1, emulator_ = -1;
};

TEST_F(RobotProcesses, TheControllerDrivesTheEmulatedBaseToTheGoal) {
  start_emulator();
  start_robot("empty_corridor",
              {"--agent", "ahead", "--can-log", path("robot.log"), "--record-run", path("robot.mcap")});
  const int code = wait_exit(robot_, 120s);
  robot_ = -1;
  EXPECT_EQ(code, 0) << outputs();
  // The run re-runs from its MCAP recording alone (no base, no bus), in its real-time timing.
  const pid_t replay = spawn({AHEAD_CLI, "replay", path("robot.mcap")}, path("replay.out"));
  EXPECT_EQ(wait_exit(replay, 60s), 0) << read_text(path("replay.out"));
  EXPECT_NE(read_text(path("replay.out")).find("(recorded in real time)"), std::string::npos);
  EXPECT_NE(read_text(path("replay.out")).find("bit-identical"), std::string::npos) << read_text(path("replay.out"));
  // ... and shows the run: the base's odometry, the commands, the world's people.
  const pid_t info = spawn({AHEAD_CLI, "mcap-info", path("robot.mcap"), "--json", path("info.json")}, path("info.out"));
  ASSERT_EQ(wait_exit(info, 60s), 0) << read_text(path("info.out"));
  const nlohmann::json channels = nlohmann::json::parse(read_text(path("info.json")), nullptr, false)["channels"];
  std::map<std::string, uint64_t> messages;
  for (const nlohmann::json& c : channels) messages[c["topic"].get<std::string>()] = c["messages"].get<uint64_t>();
  for (const char* topic :
       {"/odom", "/tf", "/control/command", "/camera/rgb/0", "/perception/paths", "/sim/truth/people"})
    EXPECT_GT(messages[topic], 0u) << topic << "\n" << read_text(path("info.out"));
  EXPECT_EQ(messages["/odom"], messages["/control/command"]);
  const nlohmann::json j = nlohmann::json::parse(read_text(path("robot.json")), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << outputs();
  EXPECT_TRUE(j.value("success", false)) << j.dump(2);
  EXPECT_EQ(j.value("collisions", -1), 0);
  EXPECT_EQ(j["failsafe"].size(), 0u) << j["failsafe"].dump();
  EXPECT_EQ(j["base"]["bad_frames"], 0);
  EXPECT_GT(j["base"]["odometry_frames"].get<int>(), 500);
  EXPECT_TRUE(j.value("base_disabled", false));
  // The --can-log file: every frame the robot received (candump -L), read back by our
  // parser and, where Debian's python3-can is installed, by can.CanutilsLogReader.
  std::map<uint32_t, int> frames_by_id;
  {
    std::istringstream lines(read_text(path("robot.log")));
    std::string line;
    while (std::getline(lines, line)) {
      hal::CanFrame f;
      int64_t stamp_ns = 0;
      std::string ifname;
      ASSERT_TRUE(hal::parse_candump_line(line, f, stamp_ns, ifname)) << line;
      ++frames_by_id[f.identifier()];
    }
  }
  EXPECT_EQ(frames_by_id[agilex::kOdometryId], j["base"]["odometry_frames"].get<int>());
  EXPECT_EQ(frames_by_id[agilex::kSystemStateId], j["base"]["state_frames"].get<int>());
  EXPECT_EQ(frames_by_id[agilex::kMotionCommandId], j["base"]["commands_sent"].get<int>() + 1);  // + the disable's zero
  if (std::system("/usr/bin/python3 -c 'import can' >/dev/null 2>&1") == 0) {
    const std::string counts = path("python_counts.txt");
    const std::string cmd =
        "/usr/bin/python3 -c 'import can, collections, sys\n"
        "c = collections.Counter(m.arbitration_id for m in can.CanutilsLogReader(sys.argv[1]))\n"
        "print(c[0x311], c[0x211], c[0x111])' " +
        path("robot.log") + " > " + counts;
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    std::istringstream in(read_text(counts));
    int odometry = -1, state = -1, commands = -1;
    in >> odometry >> state >> commands;
    EXPECT_EQ(odometry, frames_by_id[agilex::kOdometryId]);
    EXPECT_EQ(state, frames_by_id[agilex::kSystemStateId]);
    EXPECT_EQ(commands, frames_by_id[agilex::kMotionCommandId]);
  } else {
    std::printf(
        "python3-can is not installed for /usr/bin/python3 (Debian package python3-can): log read by our "
        "parser only\n");
  }
  std::this_thread::sleep_for(300ms);
  const std::vector<nlohmann::json> log = stop_emulator();
  const nlohmann::json exit = events(log, "exit").at(0);
  EXPECT_GT(exit["valid_commands"].get<int>(), 200);
  EXPECT_EQ(exit["lost_contact"], 0) << "the robot's disable puts the base in standby: no watchdog after it";
  EXPECT_EQ(exit["bad_checksum"], 0);
  EXPECT_EQ(events(log, "mode").back()["mode"], "standby");
}

// `ahead robot --dds`: the CAN base's state in the telemetry, and an operator's e-stop
// stops the base (docs/dds.md).
TEST_F(RobotProcesses, WithDdsTheBaseIsInTheTelemetryAndAnOperatorEstopStopsIt) {
  const std::string dds = "--domain " + std::to_string(dds_domain::kRobotProcesses) +
                          " --set dds.interface=lo --set dds.multicast=false --set dds.peers=127.0.0.1";
  start_emulator();
  std::vector<std::string> extra = {"--agent", "route-follower", "--dds"};
  std::istringstream words(dds);
  for (std::string w; words >> w;) extra.push_back(w);
  start_robot("empty_corridor", extra);
  ASSERT_TRUE(wait_until_moving(path("emulator.jsonl"), 100, 10s)) << outputs();
  const CliRun monitor = run_cli("monitor --json --count 3 --duration 20 " + dds);
  ASSERT_EQ(monitor.exit_code, 0) << monitor.output << outputs();
  nlohmann::json telemetry;
  std::istringstream lines(monitor.output);
  for (std::string line; std::getline(lines, line);) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded() && j.value("topic", "") == "telemetry") telemetry = j;
  }
  ASSERT_FALSE(telemetry.is_null()) << monitor.output;
  EXPECT_EQ(telemetry["base"]["state"], "enabled");
  EXPECT_EQ(telemetry["base"]["mode"], 1) << "CAN control";
  EXPECT_NEAR(telemetry["base"]["battery_v"].get<double>(), 25.2, 1e-4) << "the emulator's battery";
  const CliRun estop = run_cli("command --estop " + dds);
  ASSERT_EQ(estop.exit_code, 0) << estop.output << outputs();
  // SAFE_STOP (operator_estop) holds 1 s (--exit-after-safe-stop), then the robot ends: exit 1.
  EXPECT_EQ(wait_exit(robot_, 20s), 1) << outputs();
  robot_ = -1;
  EXPECT_NE(read_text(path("robot.out")).find("ended in SAFE_STOP (operator_estop)"), std::string::npos) << outputs();
  const std::vector<nlohmann::json> log = stop_emulator();
  const std::vector<nlohmann::json> stopped = events(log, "stopped");
  ASSERT_FALSE(stopped.empty()) << "the base came to rest";
  EXPECT_EQ(stopped.front()["fault_bits"], 0) << "stopped by the controller's ramp, not by the base's watchdog";
  EXPECT_EQ(events(log, "exit").at(0)["lost_contact"], 0);
}

TEST_F(RobotProcesses, KillingTheControllerStopsTheBaseWithinItsWatchdogAndTheRamp) {
  start_emulator();
  start_robot("empty_corridor", {"--agent", "route-follower"});
  ASSERT_TRUE(wait_until_moving(path("emulator.jsonl"), 400, 20s)) << outputs();
  ASSERT_EQ(kill(robot_, SIGKILL), 0);
  (void)wait_exit(robot_, 5s);
  robot_ = -1;
  std::this_thread::sleep_for(1500ms);  // 500 ms watchdog + 500 ms ramp from 0.5 m/s at 1 m/s^2
  // A new controller refuses the latched fault unless told to clear it.
  start_robot("empty_corridor", {"--agent", "route-follower"});
  EXPECT_EQ(wait_exit(robot_, 5s), 2) << outputs();
  EXPECT_NE(read_text(path("robot.out")).find("--clear-faults"), std::string::npos) << outputs();
  start_robot("empty_corridor", {"--agent", "route-follower", "--clear-faults"});
  const auto give_up = std::chrono::steady_clock::now() + 5s;
  while (events(read_jsonl(path("emulator.jsonl")), "cleared").empty() && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(20ms);
  EXPECT_FALSE(events(read_jsonl(path("emulator.jsonl")), "cleared").empty()) << outputs();
  kill(robot_, SIGTERM);
  EXPECT_EQ(wait_exit(robot_, 5s), 128 + SIGTERM) << outputs();
  robot_ = -1;
  const std::vector<nlohmann::json> log = stop_emulator();
  const std::vector<nlohmann::json> lost = events(log, "lost_contact");
  ASSERT_EQ(lost.size(), 1u) << outputs();
  const int64_t last_command_ms = lost[0]["last_command_ms"];
  const int64_t latched_ms = lost[0]["t_ms"];
  EXPECT_EQ(lost[0]["target_linear_mmps"], 0);  // the motors are told zero on the latch
  int64_t stopped_ms = -1;
  for (const nlohmann::json& e : events(log, "stopped")) {
    if (e["t_ms"].get<int64_t>() >= latched_ms) {
      stopped_ms = e["t_ms"];
      EXPECT_EQ(e["fault_bits"], agilex::kFaultLostContact);
      break;
    }
  }
  ASSERT_GE(stopped_ms, 0) << outputs();
  const int64_t speed_at_latch = lost[0]["linear_mmps"];
  std::printf(
      "controller killed: lost contact latched %lld ms after the last command, at rest %lld ms after it "
      "(from %lld mm/s)\n",
      static_cast<long long>(latched_ms - last_command_ms), static_cast<long long>(stopped_ms - last_command_ms),
      static_cast<long long>(speed_at_latch));
  EXPECT_GE(latched_ms - last_command_ms, 500);
  EXPECT_LE(latched_ms - last_command_ms, 510);  // the timeout, on the base's 10 ms loop
  // The ramp at 1 m/s^2 from the speed it had, plus a loop period.
  EXPECT_LE(stopped_ms - latched_ms, speed_at_latch + 10);
  // Latched until the clear frame: every status line between the latch and the clear says so.
  const int64_t cleared_ms =
      events(log, "cleared").empty() ? INT64_MAX : events(log, "cleared")[0]["t_ms"].get<int64_t>();
  int latched_lines = 0;
  for (const nlohmann::json& e : events(log, "status")) {
    const int64_t t = e["t_ms"];
    if (t < stopped_ms || t >= cleared_ms) continue;
    ++latched_lines;
    EXPECT_EQ(e["fault_bits"], agilex::kFaultLostContact) << e.dump();
    EXPECT_EQ(e["linear_mmps"], 0) << e.dump();
  }
  EXPECT_GE(latched_lines, 1);
}

TEST_F(RobotProcesses, KillingTheBaseIsSafeStopWithin300MsPlusAPeriod) {
  start_emulator();
  start_robot("empty_corridor", {"--agent", "route-follower"});
  ASSERT_TRUE(wait_until_moving(path("emulator.jsonl"), 400, 20s)) << outputs();
  ASSERT_EQ(kill(emulator_, SIGKILL), 0);
  (void)wait_exit(emulator_, 5s);
  emulator_ = -1;
  const int code = wait_exit(robot_, 10s);  // SAFE_STOP held 1 s ends the run
  robot_ = -1;
  EXPECT_EQ(code, 1) << outputs();
  const nlohmann::json j = nlohmann::json::parse(read_text(path("robot.json")), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << outputs();
  EXPECT_TRUE(j.value("ended_by_safe_stop", false));
  double safe_stop_s = -1;
  for (const nlohmann::json& t : j["failsafe"]) {
    if (t["to"] == "SAFE_STOP") {
      EXPECT_EQ(t["reason"], "base_lost") << j["failsafe"].dump();
      safe_stop_s = t["t_s"];
      break;
    }
  }
  ASSERT_GE(safe_stop_s, 0) << j["failsafe"].dump();
  const double last_state_s = j["base"]["last_state_s"];
  std::printf("base killed: SAFE_STOP %.0f ms after its last state frame\n", (safe_stop_s - last_state_s) * 1e3);
  // The driver judges the 300 ms when the tick reads the bus, a few ms after the release
  // the transition is stamped with; at most one period later.
  EXPECT_GT(safe_stop_s - last_state_s, 0.300 - 0.010);
  EXPECT_LE(safe_stop_s - last_state_s, 0.300 + 0.050 + 0.005);  // + one period; 5 ms of host scheduling
  EXPECT_EQ(j["final_command"]["linear_mps"], 0.0);
  EXPECT_EQ(j["final_command"]["angular_radps"], 0.0);
}

TEST_F(RobotProcesses, AFloodOfCorruptFramesIsIgnoredAndCounted) {
  start_emulator();
  // This test is the host: CAN control, a valid command every 20 ms, and 20 bad frames
  // and a garbage datagram with each.
  hal::UdpCanBus host;
  std::string error;
  ASSERT_TRUE(host.open(host_port_, "127.0.0.1", base_port_, {}, &error)) << error;
  const auto send = [&](const hal::CanFrame& f) { (void)host.send(f, INT64_MAX); };
  send(agilex::encode(agilex::ControlModeFrame{agilex::ControlMode::kCan}));
  uint8_t counter = 0;
  int bad_checksum = 0, bad_length = 0, repeated = 0;
  for (int i = 0; i < 100; ++i) {  // 2 s
    const hal::CanFrame good = agilex::encode(agilex::MotionCommandFrame{200, 0, ++counter});
    send(good);
    for (int k = 0; k < 5; ++k) {
      hal::CanFrame f = agilex::encode(agilex::MotionCommandFrame{-9000, 5000, static_cast<uint8_t>(counter + 1)});
      f.data[7] = static_cast<uint8_t>(f.data[7] + 1 + k);
      send(f);
      ++bad_checksum;
      f = good;
      f.dlc = static_cast<uint8_t>(k);
      send(f);
      ++bad_length;
      send(good);  // the same counter again: stale
      ++repeated;
      hal::CanFrame other;
      other.id = 0x100u + static_cast<uint32_t>(k);
      other.dlc = 8;
      send(other);
    }
    const char garbage[] = "not a cannelloni datagram";
    (void)::send(host.fd(), garbage, sizeof garbage, 0);
    std::this_thread::sleep_for(20ms);
  }
  // The base followed the valid commands only, and is still in CAN control without fault.
  hal::CanRxFrame rx;
  agilex::SystemStateFrame state;
  agilex::MotionStateFrame motion;
  bool have_state = false, have_motion = false;
  while (host.receive(rx)) {
    have_state |= agilex::decode(rx.frame, state) == agilex::DecodeError::kNone;
    have_motion |= agilex::decode(rx.frame, motion) == agilex::DecodeError::kNone;
  }
  ASSERT_TRUE(have_state && have_motion);
  EXPECT_EQ(state.mode, agilex::ControlMode::kCan);
  EXPECT_EQ(state.state, agilex::VehicleState::kNormal);
  EXPECT_EQ(state.fault_bits, 0);
  EXPECT_EQ(motion.linear_mmps, 200);
  EXPECT_EQ(motion.angular_mradps, 0);
  const nlohmann::json exit = events(stop_emulator(), "exit").at(0);
  EXPECT_EQ(exit["valid_commands"], 100);
  EXPECT_EQ(exit["bad_checksum"], bad_checksum);
  EXPECT_EQ(exit["bad_length"], bad_length);
  EXPECT_EQ(exit["repeated_counter"], repeated);
  EXPECT_EQ(exit["lost_contact"], 0);
  EXPECT_LE(exit["max_abs_linear_mmps"].get<int>(), 200);
  EXPECT_EQ(exit["max_abs_angular_mradps"], 0);
}

TEST_F(RobotProcesses, TwentyPercentFrameLossNeverRunsAway) {
  // The host asks for at most 0.3 m/s, the base could do 0.5: lost or late frames must
  // never make it go faster than it was told.
  start_emulator({"--loss", "0.2", "--seed", "2"});  // a seed that lets it reach the goal here (35 s)
  start_robot("empty_corridor", {"--agent", "route-follower", "--set", "robot.max_speed_mps=0.3"});
  const int code = wait_exit(robot_, 120s);
  robot_ = -1;
  // Either the goal, or a lost base (three state frames in a row lost) and SAFE_STOP.
  EXPECT_TRUE(code == 0 || code == 1) << outputs();
  const nlohmann::json j = nlohmann::json::parse(read_text(path("robot.json")), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << outputs();
  EXPECT_EQ(j["final_command"]["linear_mps"], 0.0);
  std::this_thread::sleep_for(1500ms);  // a lost disable: the watchdog and the ramp stop the base
  const std::vector<nlohmann::json> log = stop_emulator();
  const nlohmann::json exit = events(log, "exit").at(0);
  const std::string reason = j["failsafe"].empty() ? "none" : j["failsafe"].back().value("reason", "?");
  std::printf(
      "20 %% loss: robot exit %d (%s, last failsafe reason %s), %s after %.1f s; base: %d valid commands, "
      "lost contact %d\n",
      code, code == 0 ? "goal" : "SAFE_STOP", reason.c_str(), j.value("success", false) ? "success" : "no success",
      j.value("time_s", 0.0), exit["valid_commands"].get<int>(), exit["lost_contact"].get<int>());
  EXPECT_LE(exit["max_abs_linear_mmps"].get<int>(), 300);
  EXPECT_LE(exit["max_abs_angular_mradps"].get<int>(), 1200);
  EXPECT_GT(exit["valid_commands"].get<int>(), 100) << "the seed should let it drive a while under loss";
  EXPECT_EQ(events(log, "status").back()["linear_mmps"], 0);
  EXPECT_EQ(events(log, "status").back()["angular_mradps"], 0);
  if (code == 0) {
    EXPECT_TRUE(j.value("success", false));
  }
}

TEST_F(RobotProcesses, BadInputIsAClearErrorWithin2Seconds) {
  struct Case {
    std::vector<std::string> args;
    const char* expect;
  };
  const std::string nobody = "udp:" + std::to_string(host_port_) + ":127.0.0.1:" + std::to_string(base_port_);
  const std::vector<Case> cases = {
      {{"--can", "serial:/dev/ttyS0"}, "accepted"},
      {{"--can", "udp:99999:127.0.0.1:1"}, "udp"},
      {{"--can", nobody}, "never answered"},  // nobody listens there
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {AHEAD_CLI, "robot", "--scenario", "empty_corridor"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto start = std::chrono::steady_clock::now();
    const pid_t pid = spawn(args, path("bad.out"));
    const int code = wait_exit(pid, 10s);
    const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::string out = read_text(path("bad.out"));
    EXPECT_EQ(code, 2) << c.args[1] << ": " << out;
    EXPECT_NE(out.find(c.expect), std::string::npos) << out;
    EXPECT_LT(took_s, 2.0) << c.args[1];
  }
}

}  // namespace
}  // namespace ahead::test
