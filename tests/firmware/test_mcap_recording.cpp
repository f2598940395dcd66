// MCAP run recordings (`--record-run FILE.mcap`): the file replays bit-identical from its
// /ahead/replay channel alone; the viewing channels carry what the loop did (checked here
// against the run; tests/mcap_check validates them with npm's independent reader and
// Foxglove's schemas); a file cut short is a clear error naming its last whole record or
// replays up to it; the replay channel does not depend on the host; recording allocates
// nothing on the loop.
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "firmware_like/mcap.hpp"
#include "firmware_like/run_replay.hpp"
#include "firmware_like/sim_episode.hpp"
#include "tests/support/builtin_scenario.hpp"
#include "tests/support/episode_heap_ops.hpp"

namespace ahead::firmware {
namespace {

std::string temp_path(const std::string& stem) {
  const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  return (std::filesystem::temp_directory_path() /
          ("ahead_mcap_" + test + "_" + stem + "_" + std::to_string(::getpid()) + ".mcap"))
      .string();
}

EpisodeOutcome record(const std::string& path, const std::string& scenario, double limit_s, bool real_time = false) {
  EpisodeOptions options;
  options.agent = "ahead";
  options.params.sim.episode_limit_s = limit_s;
  options.paced_real_time = real_time;
  options.record_run_path = path;
  SimEpisode run;
  std::string error;
  EXPECT_TRUE(run.setup(test::builtin_scenario(scenario), options, &error)) << error;
  EpisodeOutcome out = run.run();
  EXPECT_EQ(out.record_error, "");
  EXPECT_EQ(out.record_ticks_lost, 0u);
  return out;
}

struct Messages {
  std::map<std::string, std::vector<std::string>> by_topic;  // payloads in file order
  mcap::ReadSummary summary;
};
Messages read_messages(const std::string& path) {
  Messages out;
  std::string error;
  const auto keep = [&](const mcap::Channel& c, const mcap::MessageView& m, std::string&) {
    out.by_topic[c.topic].emplace_back(reinterpret_cast<const char*>(m.data), m.size);
    return true;
  };
  EXPECT_TRUE(mcap::read_file(path, keep, out.summary, error)) << error;
  return out;
}

std::vector<uint8_t> base64_decode(const std::string& text) {
  std::vector<uint8_t> out;
  uint32_t bits = 0;
  int count = 0;
  for (char ch : text) {
    if (ch == '=') break;
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* at = std::strchr(alphabet, ch);
    if (at == nullptr || ch == 0) {
      ADD_FAILURE() << "not base64: " << ch;
      return {};
    }
    bits = bits << 6 | static_cast<uint32_t>(at - alphabet);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out.push_back(static_cast<uint8_t>(bits >> count));
    }
  }
  return out;
}

int64_t stamp_ns(const nlohmann::json& message) {
  return message.at("timestamp").at("sec").get<int64_t>() * 1'000'000'000 +
         message.at("timestamp").at("nsec").get<int64_t>();
}

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// The top-level records as the MCAP spec lays them out (opcode u8, length u64 LE): their
// (offset, opcode, end), parsed here independently of the reader under test.
struct TopRecord {
  size_t offset = 0;
  uint8_t opcode = 0;
  size_t end = 0;
};
std::vector<TopRecord> top_records(const std::vector<uint8_t>& b) {
  std::vector<TopRecord> out;
  for (size_t at = 8; at + 9 <= b.size();) {
    uint64_t length = 0;
    for (size_t i = 0; i < 8; ++i) length |= static_cast<uint64_t>(b[at + 1 + i]) << (8 * i);
    if (at + 9 + length > b.size()) break;
    out.push_back({at, b[at], at + 9 + static_cast<size_t>(length)});
    at = out.back().end;
    if (out.back().opcode == 0x02) break;  // the footer: the closing magic follows
  }
  return out;
}

TEST(McapRecording, ReplaysBitIdenticalFromTheFileAndShowsTheRun) {
  const std::string path = temp_path("run");
  const EpisodeOutcome recorded = record(path, "corridor_oncoming", 20.0);
  ReplayReport report;
  std::string error;
  ASSERT_TRUE(replay_run(path, false, report, error)) << error;
  EXPECT_EQ(report.divergence, "");
  EXPECT_EQ(report.replayed_ticks, recorded.ticks);
  EXPECT_NE(report.end_yaml.find("ticks: " + std::to_string(recorded.ticks)), std::string::npos);

  const Messages m = read_messages(path);
  EXPECT_TRUE(m.summary.complete);
  EXPECT_FALSE(m.summary.truncated);
  // A message per tick where the channel is per tick.
  for (const char* topic : {"/tf", "/odom", "/control/command", "/rt/stage_times", "/sim/truth/people"}) {
    EXPECT_EQ(m.by_topic.count(topic) ? m.by_topic.at(topic).size() : 0u, recorded.ticks) << topic;
  }
  // Camera view 0 at every panorama (10 Hz), the others every 10th; the SOGM every 5th forecast.
  const size_t panoramas = m.by_topic.at("/camera/rgb/0").size();
  EXPECT_GE(panoramas, recorded.ticks / 2 - 2);
  EXPECT_EQ(m.by_topic.at("/camera/depth/0").size(), panoramas);
  EXPECT_EQ(m.by_topic.at("/camera/rgb/5").size(), (panoramas + 9) / 10);
  EXPECT_GT(m.by_topic.at("/perception/sogm/dynamic/7").size(), 0u);
  EXPECT_EQ(m.by_topic.at("/perception/sogm/static/0").size(), m.by_topic.at("/perception/sogm/movable/3").size());
  for (const char* topic : {"/perception/people", "/perception/paths", "/planning/risk", "/planning/decision",
                            "/safety/failsafe", "/map/static"}) {
    EXPECT_GT(m.by_topic.count(topic) ? m.by_topic.at(topic).size() : 0u, 0u) << topic;
  }
  ASSERT_EQ(m.by_topic.at("/sim/metrics").size(), 1u);
  const nlohmann::json metrics = nlohmann::json::parse(m.by_topic.at("/sim/metrics")[0]);
  EXPECT_EQ(metrics.at("ticks").get<double>(), static_cast<double>(recorded.ticks));
  EXPECT_EQ(metrics.at("success").get<bool>(), recorded.metrics.success);

  // The viewing channels say what the loop did: the last odometry is the run's last
  // pose, the commands are the ones the replay channel holds.
  const nlohmann::json last_odom = nlohmann::json::parse(m.by_topic.at("/odom").back());
  RunRecording recording;
  ASSERT_TRUE(load_run_recording(path, false, recording, error)) << error;
  hal::Pose2D last_pose;
  for (const HalCall& c : recording.ticks.back().calls) {
    if (c.kind == HalCallKind::kReadOdometry) last_pose = c.odometry.pose;
  }
  EXPECT_DOUBLE_EQ(last_odom.at("pose").at("position").at("x").get<double>(), last_pose.x_m);
  EXPECT_DOUBLE_EQ(last_odom.at("pose").at("position").at("y").get<double>(), last_pose.y_m);
  const nlohmann::json rotation = nlohmann::json::parse(m.by_topic.at("/tf").back())["transforms"][0]["rotation"];
  EXPECT_NEAR(rotation.at("z").get<double>(), std::sin(0.5 * last_pose.yaw_rad), 1e-12);
  EXPECT_NEAR(rotation.at("w").get<double>(), std::cos(0.5 * last_pose.yaw_rad), 1e-12);
  // The depth images are the panoramas the loop read (the replay channel's frames): the
  // slots were not overwritten before the writer encoded them.
  hal::PanoramaFrame frame;
  frame.allocate(hal::CameraSpec{});
  size_t same_images = 0;
  const std::vector<std::string>& depth = m.by_topic.at("/camera/depth/0");
  for (const std::string& text : depth) {
    const nlohmann::json image = nlohmann::json::parse(text);
    const std::vector<uint8_t> data = base64_decode(image.at("data").get<std::string>());
    for (const RecordedFrame& f : recording.frames) {
      if (f.stamp_ns != stamp_ns(image)) continue;
      ASSERT_TRUE(decode_frame(f, frame, error)) << error;
      const cv::Mat& d = frame.depth_m[0];
      ASSERT_EQ(data.size(), static_cast<size_t>(d.rows * d.cols * 2));
      bool same = true;
      for (int i = 0; i < d.rows * d.cols && same; ++i) {
        const float metres = d.ptr<float>()[i];
        const uint16_t mm =
            std::isfinite(metres) && metres > 0 ? static_cast<uint16_t>(std::min(metres * 1000.0f, 65535.0f)) : 0;
        same = (data[2 * static_cast<size_t>(i)] | data[2 * static_cast<size_t>(i) + 1] << 8) == mm;
      }
      same_images += same;
    }
  }
  EXPECT_EQ(same_images, depth.size());
  size_t same_commands = 0;
  for (size_t i = 0; i < recording.ticks.size(); ++i) {
    const nlohmann::json c = nlohmann::json::parse(m.by_topic.at("/control/command")[i]);
    same_commands += c.at("linear_mps").get<double>() == recording.ticks[i].outputs.command.linear_mps &&
                     c.at("angular_radps").get<double>() == recording.ticks[i].outputs.command.angular_radps;
  }
  EXPECT_EQ(same_commands, recording.ticks.size());
  // A decision's script is the one the robot then executed (non-empty, known actions).
  const nlohmann::json decision = nlohmann::json::parse(m.by_topic.at("/planning/decision").front());
  EXPECT_EQ(decision.at("reason").get<std::string>(), "start");
  EXPECT_FALSE(decision.at("script").empty());
  std::filesystem::remove(path);
}

// The camera channels' PNG, read back by the format's rules (zlib, chunk CRCs): RGB order.
TEST(McapRecording, ThePngEncoderWritesTheImagesPixelsInRgbOrder) {
  cv::Mat bgr(3, 5, CV_8UC3);
  for (int r = 0; r < bgr.rows; ++r) {
    for (int c = 0; c < bgr.cols; ++c) bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(10 * c, 100 + r, 200);  // B, G, R
  }
  std::vector<uint8_t> raw, png;
  encode_png(bgr, raw, png);
  ASSERT_GT(png.size(), 8u + 25 + 12 + 12);
  EXPECT_EQ(std::memcmp(png.data(), "\x89PNG\r\n\x1a\n", 8), 0);
  const auto u32 = [&](size_t at) {
    return static_cast<uint32_t>(png[at]) << 24 | static_cast<uint32_t>(png[at + 1]) << 16 |
           static_cast<uint32_t>(png[at + 2]) << 8 | png[at + 3];
  };
  std::vector<uint8_t> idat;
  std::vector<std::string> types;
  for (size_t at = 8; at + 12 <= png.size();) {
    const uint32_t size = u32(at);
    const std::string type(reinterpret_cast<const char*>(&png[at + 4]), 4);
    types.push_back(type);
    EXPECT_EQ(u32(at + 8 + size), static_cast<uint32_t>(crc32(0L, &png[at + 4], size + 4))) << type;
    if (type == "IHDR") {
      EXPECT_EQ(u32(at + 8), 5u);
      EXPECT_EQ(u32(at + 12), 3u);
      EXPECT_EQ(png[at + 16], 8);  // bit depth
      EXPECT_EQ(png[at + 17], 2);  // RGB
    }
    if (type == "IDAT") idat.insert(idat.end(), &png[at + 8], &png[at + 8] + size);
    at += 12 + size;
  }
  EXPECT_EQ(types, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
  std::vector<uint8_t> pixels(3 * (1 + 3 * 5));
  uLongf size = pixels.size();
  ASSERT_EQ(uncompress(pixels.data(), &size, idat.data(), idat.size()), Z_OK);
  ASSERT_EQ(size, pixels.size());
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ(pixels[r * 16], 0) << "filter byte";
    for (int c = 0; c < 5; ++c) {
      const uint8_t* rgb = &pixels[r * 16 + 1 + 3 * c];
      EXPECT_EQ(rgb[0], 200);
      EXPECT_EQ(rgb[1], 100 + r);
      EXPECT_EQ(rgb[2], 10 * c);
    }
  }
}

TEST(McapRecording, ARealTimeRunReplaysBitExact) {
  const std::string path = temp_path("real_time");
  const EpisodeOutcome recorded = record(path, "doorway", 4.0, /*real_time=*/true);
  ReplayReport report;
  std::string error;
  ASSERT_TRUE(replay_run(path, false, report, error)) << error;
  EXPECT_TRUE(report.header.real_time);
  EXPECT_EQ(report.divergence, "");
  EXPECT_EQ(report.replayed_ticks, recorded.ticks);
  // Real time drops views rather than wait (counted); here the writer kept up.
  const Messages m = read_messages(path);
  EXPECT_EQ(m.by_topic.at("/odom").size() + recorded.record_view_ticks_lost, recorded.ticks);
  EXPECT_GT(m.by_topic.at("/camera/rgb/0").size(), recorded.ticks / 3);
  std::filesystem::remove(path);
}

// The replay channel holds only what the run computed: the same seed gives the same
// records, while the viewing channels carry host timing (/rt/stage_times).
TEST(McapRecording, TheSameSeedRecordsTheSameReplayChannel) {
  const std::string a = temp_path("a"), b = temp_path("b");
  record(a, "doorway", 8.0);
  record(b, "doorway", 8.0);
  const Messages ma = read_messages(a), mb = read_messages(b);
  ASSERT_GT(ma.by_topic.at("/ahead/replay").size(), 100u);
  EXPECT_EQ(ma.by_topic.at("/ahead/replay"), mb.by_topic.at("/ahead/replay"));
  EXPECT_EQ(ma.by_topic.at("/odom"), mb.by_topic.at("/odom"));
  std::filesystem::remove(a);
  std::filesystem::remove(b);
}

// A crash leaves the chunks written before it: the file is an error naming the end of
// its last whole record, and replays the ticks of the whole chunks when asked.
TEST(McapRecording, ACutShortFileIsAnErrorOrReplaysUpToItsLastWholeChunk) {
  const std::string path = temp_path("cut");
  EpisodeOptions options;
  const EpisodeOutcome recorded = record(path, "corridor_oncoming", 10.0);
  std::vector<uint8_t> bytes = read_bytes(path);
  const std::vector<TopRecord> records = top_records(bytes);
  ASSERT_FALSE(records.empty());
  EXPECT_EQ(records.back().opcode, 0x02);  // a whole file ends with its footer
  // Cut in the middle of a chunk past the first few.
  std::vector<TopRecord> chunks;
  for (const TopRecord& r : records) {
    if (r.opcode == 0x06) chunks.push_back(r);
  }
  ASSERT_GE(chunks.size(), 4u) << "expected several chunks (the recorder closes one at least every 1 MiB)";
  RunRecording recording;
  std::string error;
  // Cut in the summary section (after Data End): every record is there; it replays as is.
  size_t data_end = 0;
  for (const TopRecord& r : records) {
    if (r.opcode == 0x0F) data_end = r.end;
  }
  ASSERT_GT(data_end, 0u);
  std::vector<uint8_t> in_summary(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(data_end + 20));
  write_bytes(path, in_summary);
  ASSERT_TRUE(load_run_recording(path, false, recording, error)) << error;
  EXPECT_EQ(recording.ticks.size(), recorded.ticks);
  EXPECT_NE(recording.end_yaml, "");
  // A corrupt length inside a whole file (it still ends with the closing magic) is an
  // error, not a cut: --allow-truncated must not replay a silent prefix.
  std::vector<uint8_t> corrupt = bytes;
  corrupt[chunks[2].offset + 8] ^= 0x40;  // the length's top byte
  write_bytes(path, corrupt);
  EXPECT_FALSE(load_run_recording(path, true, recording, error));
  EXPECT_NE(error.find("corrupt length"), std::string::npos) << error;

  const TopRecord& cut_in = chunks[chunks.size() / 2];
  const size_t cut = cut_in.offset + (cut_in.end - cut_in.offset) / 2;
  size_t last_good = 8;
  for (const TopRecord& r : records) {
    if (r.end <= cut) last_good = r.end;
  }
  bytes.resize(cut);
  write_bytes(path, bytes);
  EXPECT_FALSE(load_run_recording(path, false, recording, error));
  EXPECT_NE(error.find("cut short: its last whole record ends at byte " + std::to_string(last_good)), std::string::npos)
      << error;
  EXPECT_NE(error.find("--allow-truncated"), std::string::npos) << error;
  ReplayReport report;
  ASSERT_TRUE(replay_run(path, true, report, error)) << error;
  EXPECT_TRUE(report.truncated);
  EXPECT_EQ(report.last_good_offset, last_good);
  EXPECT_GT(report.recorded_ticks, 0u);
  EXPECT_LT(report.recorded_ticks, recorded.ticks);
  EXPECT_EQ(report.replayed_ticks, report.recorded_ticks);
  EXPECT_EQ(report.divergence, "");
  EXPECT_EQ(report.end_yaml, "");

  // A corrupt chunk is an error naming where it is, even when asked to allow truncation.
  bytes = read_bytes(path);
  bytes[chunks[1].offset + (chunks[1].end - chunks[1].offset) / 2] ^= 0x5a;
  write_bytes(path, bytes);
  EXPECT_FALSE(load_run_recording(path, true, recording, error));
  EXPECT_NE(error.find("at byte "), std::string::npos) << error;
  std::filesystem::remove(path);
}

TEST(McapRecording, RecordingAllocatesNothingOnTheLoopThread) {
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
  const Messages m = read_messages(path);
  EXPECT_EQ(m.by_topic.at("/odom").size(), out.ticks);  // lockstep waits: nothing dropped
  EXPECT_EQ(out.record_view_ticks_lost + out.record_view_items_lost, 0u);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ahead::firmware
