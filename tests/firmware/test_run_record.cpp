// Run recordings (--record-run) and their replay (firmware::replay_run): recorded runs of
// the offline agents replay bit-identical without the simulator; a changed recording is
// caught at the tick it changes; a corrupt or cut-short file is a clear error (or, when
// asked, replays up to its last whole record); recording allocates nothing on the loop.
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "firmware_like/run_replay.hpp"
#include "firmware_like/sim_episode.hpp"
#include "firmware_like/task_table.hpp"
#include "tests/support/builtin_scenario.hpp"
#include "tests/support/episode_heap_ops.hpp"

namespace ahead::firmware {
namespace {

std::string temp_path(const std::string& stem) {
  std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  for (char& c : test) c = c == '/' ? '_' : c;  // parameterised tests' names have slashes
  return (std::filesystem::temp_directory_path() /
          ("ahead_run_" + test + "_" + stem + "_" + std::to_string(::getpid()) + ".rec"))
      .string();
}

// Records `limit_s` of a built-in scenario with agent; the outcome of the recorded run.
EpisodeOutcome record(const std::string& path, const std::string& scenario, const std::string& agent, double limit_s,
                      const std::vector<std::string>& faults = {}) {
  EpisodeOptions options;
  options.agent = agent;
  options.params.sim.episode_limit_s = limit_s;
  options.record_run_path = path;
  for (const std::string& text : faults) {
    sim::FaultInjection f;
    std::string error;
    EXPECT_TRUE(sim::parse_fault_injection(text, f, error)) << error;
    options.faults.push_back(f);
  }
  SimEpisode run;
  std::string error;
  EXPECT_TRUE(run.setup(test::builtin_scenario(scenario), options, &error)) << error;
  EpisodeOutcome out = run.run();
  EXPECT_EQ(out.record_error, "");
  EXPECT_EQ(out.record_ticks_lost, 0u);
  return out;
}

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}
uint32_t u32_at(const std::vector<uint8_t>& b, size_t at) {
  return static_cast<uint32_t>(b[at]) | static_cast<uint32_t>(b[at + 1]) << 8 | static_cast<uint32_t>(b[at + 2]) << 16 |
         static_cast<uint32_t>(b[at + 3]) << 24;
}

// The records of a file: (offset, type, payload bytes), as docs/replay.md lays them out.
struct RawRecord {
  size_t offset = 0;
  uint32_t type = 0;
  uint32_t size = 0;
};
std::vector<RawRecord> raw_records(const std::vector<uint8_t>& b) {
  std::vector<RawRecord> out;
  for (size_t at = 12; at + 8 <= b.size();) {
    const RawRecord r{at, u32_at(b, at), u32_at(b, at + 4)};
    if (at + 12 + r.size > b.size()) break;
    out.push_back(r);
    at += 12 + r.size;
  }
  return out;
}
// Rewrites a record's CRC after a test changed its payload (a consistent forgery).
void fix_crc(std::vector<uint8_t>& b, const RawRecord& r) {
  const uint32_t crc = static_cast<uint32_t>(crc32(0L, b.data() + r.offset + 8, r.size));
  for (size_t i = 0; i < 4; ++i) b[r.offset + 8 + r.size + i] = static_cast<uint8_t>(crc >> (8 * i));
}

class RecordedAgent : public ::testing::TestWithParam<const char*> {};

TEST_P(RecordedAgent, ReplaysBitIdenticalWithoutTheSimulator) {
  const std::string path = temp_path(GetParam());
  const EpisodeOutcome recorded = record(path, "corridor_oncoming", GetParam(), 20.0);
  ReplayReport report;
  std::string error;
  ASSERT_TRUE(replay_run(path, false, report, error)) << error;
  EXPECT_EQ(report.divergence, "");
  EXPECT_EQ(report.recorded_ticks, recorded.ticks);
  EXPECT_EQ(report.replayed_ticks, recorded.ticks);
  EXPECT_EQ(report.header.agent, GetParam());
  EXPECT_NE(report.end_yaml.find("ticks: " + std::to_string(recorded.ticks)), std::string::npos) << report.end_yaml;
  std::filesystem::remove(path);
}

// The offline AHead agent with parallel and serial Cerebellum workers, without PRA, the
// two baselines and the route follower.
INSTANTIATE_TEST_SUITE_P(Agents, RecordedAgent,
                         ::testing::Values("ahead", "ahead-serial", "ahead-no-pra", "reactive", "anticipatory",
                                           "route-follower"),
                         [](const ::testing::TestParamInfo<const char*>& agent) {
                           std::string name = agent.param;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

TEST(RunRecording, ARunWithInjectedFaultsReplays) {
  const std::string path = temp_path("faults");
  const EpisodeOutcome recorded =
      record(path, "corridor_oncoming", "ahead", 15.0, {"camera-freeze@4", "worker-throw@6", "odometry-freeze@10"});
  EXPECT_GT(recorded.failsafe.transitions, 0u);
  ReplayReport report;
  std::string error;
  ASSERT_TRUE(replay_run(path, false, report, error)) << error;
  EXPECT_EQ(report.divergence, "");
  EXPECT_EQ(report.replayed_ticks, recorded.ticks);
  EXPECT_EQ(report.header.faults.size(), 3u);
  std::filesystem::remove(path);
}

// Real time: the timing is recorded with the inputs (every clock read, which polls found
// a worker's answer, when a worker was seen dead), so a run with cycle slips, dropped
// results and a dying worker replays bit-exact, however the host ran it.
TEST(RunRecording, ARealTimeRunReplaysItsTimingBitExact) {
  const std::string path = temp_path("real_time");
  EpisodeOptions options;
  options.agent = "ahead";
  options.paced_real_time = true;
  options.params.sim.episode_limit_s = 6.0;
  // 1.5 x 40 ms of agent time on every tick from 2 s: past the 50 ms period (slips).
  options.params.stage_budget_ns[static_cast<size_t>(Task::kAgent)] = 40'000'000;
  options.params.tick_deadline_ns = 50'000'000;
  options.record_run_path = path;
  for (const char* text : {"stage-overrun@2", "worker-throw@3", "llm-hang@4"}) {
    sim::FaultInjection f;
    std::string error;
    ASSERT_TRUE(sim::parse_fault_injection(text, f, error)) << error;
    options.faults.push_back(f);
  }
  EpisodeOutcome recorded;
  {
    SimEpisode run;
    std::string error;
    ASSERT_TRUE(run.setup(test::builtin_scenario("corridor_oncoming"), options, &error)) << error;
    recorded = run.run();
  }
  ASSERT_EQ(recorded.record_error, "");
  EXPECT_GT(recorded.cycle_slips, 0u);
  EXPECT_GT(recorded.stage_overruns, 0u);
  EXPECT_GT(recorded.brain_requests.failures, 0u);  // the worker died
  ReplayReport report;
  std::string error;
  ASSERT_TRUE(replay_run(path, false, report, error)) << error;
  EXPECT_TRUE(report.header.real_time);
  EXPECT_EQ(report.divergence, "");
  EXPECT_EQ(report.replayed_ticks, recorded.ticks);
  RunRecording recording;
  ASSERT_TRUE(load_run_recording(path, false, recording, error)) << error;
  size_t reads = 0, polls = 0;
  for (const TickRecord& t : recording.ticks) {
    reads += t.clock_read_count;
    polls += t.poll_count;
  }
  EXPECT_GT(reads, recording.ticks.size() * 10);
  EXPECT_GT(polls, 0u);
  std::filesystem::remove(path);
}

TEST(RunRecording, TheSameSeedRecordsTheSameBytes) {
  const std::string a = temp_path("a"), b = temp_path("b");
  record(a, "doorway", "ahead", 10.0);
  record(b, "doorway", "ahead", 10.0);
  EXPECT_EQ(read_bytes(a), read_bytes(b));
  std::filesystem::remove(a);
  std::filesystem::remove(b);
}

// The n-th tick record (0-based) and its tick number.
RawRecord tick_record(const std::vector<uint8_t>& bytes, size_t n) {
  size_t seen = 0;
  for (const RawRecord& r : raw_records(bytes)) {
    if (r.type == static_cast<uint32_t>(RunRecordType::kTick) && seen++ == n) return r;
  }
  ADD_FAILURE() << "no tick record " << n;
  return {};
}

TEST(RunRecording, AChangedCommandIsCaughtAtItsTick) {
  const std::string path = temp_path("command");
  record(path, "corridor_oncoming", "ahead", 10.0);
  std::vector<uint8_t> bytes = read_bytes(path);
  RunRecording recording;
  std::string error;
  ASSERT_TRUE(load_run_recording(path, false, recording, error)) << error;
  // Tick 60's send_velocity is its last HAL call; its command (stamp, linear, angular,
  // stop) sits just before the timing counts (0 and 0 in lockstep) and the outputs (4
  // digests, context, index, action, value, state, command: 8 * 5 + 4 + 1 + 4 + 1 + 25
  // bytes) at the record's end.
  const TickRecord& tick = recording.ticks[60];
  ASSERT_EQ(tick.calls[tick.call_count - 1].kind, HalCallKind::kSendVelocity);
  ASSERT_EQ(tick.clock_read_count + tick.poll_count, 0u);
  const RawRecord r = tick_record(bytes, 60);
  const size_t outputs = 8 * 5 + 4 + 1 + 4 + 1 + 25;
  const size_t linear_at = r.offset + 8 + r.size - outputs - 2 - 25 + 8;  // after the command's stamp
  bytes[linear_at + 7] ^= 0x40;                                           // the double's exponent
  fix_crc(bytes, r);
  write_bytes(path, bytes);
  ReplayReport report;
  ASSERT_TRUE(replay_run(path, false, report, error)) << error;
  EXPECT_EQ(report.replayed_ticks, 60u);
  EXPECT_NE(report.divergence.find("tick 60 (t=3.050 s): the command to the base differs"), std::string::npos)
      << report.divergence;
  std::filesystem::remove(path);
}

TEST(RunRecording, AChangedOdometryChangesTheOutputsFromItsTickOn) {
  const std::string path = temp_path("odometry");
  record(path, "corridor_oncoming", "ahead", 10.0);
  std::vector<uint8_t> bytes = read_bytes(path);
  RunRecording recording;
  std::string error;
  ASSERT_TRUE(load_run_recording(path, false, recording, error)) << error;
  // Tick 81 (a perception tick): the odometry's pose x, its exponent changed (far off).
  const size_t n = 81;
  const TickRecord& tick = recording.ticks[n];
  size_t at = 8 + 8 + 1 + 1;  // tick, release, overflow flag, call count
  bool patched = false;
  std::vector<uint8_t> patched_bytes = bytes;
  const RawRecord r = tick_record(bytes, n);
  for (uint32_t i = 0; i < tick.call_count; ++i) {
    const HalCall& c = tick.calls[i];
    at += 3 + (c.status == rt::StatusCode::kOk ? 0 : c.message.view().size());  // kind, status, message
    if (c.kind == HalCallKind::kReadOdometry) {
      patched_bytes[r.offset + 8 + at + 8 + 7] ^= 0x01;  // pose.x's top byte, after the stamp
      patched = true;
      break;
    }
    switch (c.kind) {  // the payload by kind (docs/replay.md)
      case HalCallKind::kReadStatus: at += 11; break;
      case HalCallKind::kReadPanorama: at += 8; break;
      case HalCallKind::kSendVelocity: at += 25; break;
      default: break;  // enable, disable, clear_faults: none
    }
  }
  ASSERT_TRUE(patched);
  fix_crc(patched_bytes, r);
  write_bytes(path, patched_bytes);
  ReplayReport report;
  ASSERT_TRUE(replay_run(path, false, report, error)) << error;
  // Perception reads the pose on this tick: the forecast made from it differs at once.
  EXPECT_EQ(report.replayed_ticks, n);
  EXPECT_EQ(report.divergence.rfind("tick 81 (t=4.100 s): ", 0), 0u) << report.divergence;
  std::filesystem::remove(path);
}

TEST(RunRecording, ACutShortFileIsAnErrorOrReplaysUpToItsLastWholeRecord) {
  const std::string path = temp_path("cut");
  const EpisodeOutcome recorded = record(path, "corridor_oncoming", "ahead", 10.0);
  std::vector<uint8_t> bytes = read_bytes(path);
  const std::vector<RawRecord> records = raw_records(bytes);
  // Cut inside the record after the 100th tick (a crash while writing it).
  const RawRecord cut_after = tick_record(bytes, 99);
  const size_t good = cut_after.offset + 12 + cut_after.size;
  bytes.resize(good + 5);
  write_bytes(path, bytes);
  RunRecording recording;
  std::string error;
  EXPECT_FALSE(load_run_recording(path, false, recording, error));
  EXPECT_NE(error.find("cut short after byte " + std::to_string(good)), std::string::npos) << error;
  EXPECT_NE(error.find("--allow-truncated"), std::string::npos) << error;
  ReplayReport report;
  EXPECT_FALSE(replay_run(path, false, report, error));
  ASSERT_TRUE(replay_run(path, true, report, error)) << error;
  EXPECT_TRUE(report.truncated);
  EXPECT_EQ(report.last_good_offset, good);
  EXPECT_EQ(report.recorded_ticks, 100u);
  EXPECT_EQ(report.replayed_ticks, 100u);
  EXPECT_EQ(report.divergence, "");
  EXPECT_EQ(report.end_yaml, "");
  EXPECT_LT(report.recorded_ticks, recorded.ticks);
  std::filesystem::remove(path);
}

TEST(RunRecording, AFileWithNoWholeTickIsAnError) {
  const std::string path = temp_path("no_tick");
  record(path, "doorway", "route-follower", 3.0);
  std::vector<uint8_t> bytes = read_bytes(path);
  const RawRecord header = raw_records(bytes).at(0);
  ASSERT_EQ(header.type, static_cast<uint32_t>(RunRecordType::kHeader));
  bytes.resize(header.offset + 12 + header.size + 3);  // the header, then a record cut short
  write_bytes(path, bytes);
  ReplayReport report;
  std::string error;
  EXPECT_FALSE(replay_run(path, true, report, error));
  EXPECT_NE(error.find("no tick to replay (0 in the file)"), std::string::npos) << error;
  std::filesystem::remove(path);
}

TEST(RunRecording, ACorruptFileIsAClearError) {
  const std::string path = temp_path("corrupt");
  record(path, "doorway", "route-follower", 3.0);
  const std::vector<uint8_t> good = read_bytes(path);
  RunRecording recording;
  std::string error;

  std::vector<uint8_t> bytes = good;
  const RawRecord tick = tick_record(bytes, 10);
  bytes[tick.offset + 8 + 3] ^= 0xff;  // a payload byte; the CRC no longer matches
  write_bytes(path, bytes);
  EXPECT_FALSE(load_run_recording(path, true, recording, error));
  EXPECT_NE(error.find("at byte " + std::to_string(tick.offset) + ": CRC mismatch"), std::string::npos) << error;

  bytes = good;
  bytes[0] = 'X';
  write_bytes(path, bytes);
  EXPECT_FALSE(load_run_recording(path, true, recording, error));
  EXPECT_NE(error.find("not a run recording"), std::string::npos) << error;

  bytes = good;
  bytes[8] = 99;  // version
  write_bytes(path, bytes);
  EXPECT_FALSE(load_run_recording(path, true, recording, error));
  EXPECT_NE(error.find("recording version 99"), std::string::npos) << error;

  EXPECT_FALSE(load_run_recording(path + ".missing", true, recording, error));
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;
  std::filesystem::remove(path);
}

TEST(RunRecording, RecordingAllocatesNothingOnTheLoopThread) {
  if (!test::allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator";
  const std::string path = temp_path("alloc");
  EpisodeOptions options;
  options.agent = "ahead";
  options.record_run_path = path;
  const test::EpisodeHeapOps counted = test::count_episode_heap_ops(test::builtin_scenario("doorway"), options);
  const EpisodeOutcome& out = counted.outcome;
  EXPECT_GT(counted.counted_ticks, 200);
  EXPECT_EQ(counted.ops.allocations, 0u);
  EXPECT_EQ(counted.ops.frees, 0u);
  EXPECT_EQ(out.record_error, "");
  RunRecording recording;
  std::string error;
  ASSERT_TRUE(load_run_recording(path, false, recording, error)) << error;
  EXPECT_EQ(recording.ticks.size(), out.ticks);
  EXPECT_GT(recording.frames.size(), out.ticks / 3);  // 10 Hz panoramas at 20 Hz ticks
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ahead::firmware
