// candump -L lines (checked against can-utils' lib.c snprintf_canframe and candump.c),
// and CanLogRecorder writing a live log that parses back, here and in python-can.
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hal/can_loopback.hpp"
#include "hal/candump_log.hpp"
#include "rt/random.hpp"
#include "rt/time.hpp"

namespace ahead::hal {
namespace {

constexpr int64_t kFarDeadlineNs = INT64_MAX;

CanFrame frame_of(uint32_t id, uint8_t dlc, std::initializer_list<uint8_t> data = {}) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  size_t i = 0;
  for (uint8_t b : data) f.data[i++] = b;
  return f;
}

std::string format(const CanFrame& f, int64_t realtime_ns, const char* ifname = "can0") {
  std::array<char, kCandumpLineMax> out{};
  const size_t n = format_candump_line(f, realtime_ns, ifname, out.data(), out.size());
  return std::string(out.data(), n);
}

int64_t realtime_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * rt::kNsPerS + ts.tv_nsec;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("ahead_candump_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

std::vector<std::string> read_lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(CandumpFormat, MatchesHandWrittenLines) {
  const int64_t t_ns = 1702839999'123456'789;  // microseconds are truncated, as candump does
  EXPECT_EQ(format(frame_of(0x111, 8, {1, 2, 3, 4, 5, 6, 7, 8}), t_ns),
            "(1702839999.123456) can0 111#0102030405060708");
  EXPECT_EQ(format(frame_of(CanFrame::kExtendedFlag | 0x12345678, 3, {0xAB, 0xCD, 0xEF}), 1'000'001'000, "vcan0"),
            "(0000000001.000001) vcan0 12345678#ABCDEF");
  EXPECT_EQ(format(frame_of(0x001, 0), t_ns), "(1702839999.123456) can0 001#");
  EXPECT_EQ(format(frame_of(CanFrame::kRemoteFlag | 0x7FF, 0), t_ns), "(1702839999.123456) can0 7FF#R");
  EXPECT_EQ(format(frame_of(CanFrame::kRemoteFlag | CanFrame::kExtendedFlag | 0x1ABCDEF0, 5), t_ns),
            "(1702839999.123456) can0 1ABCDEF0#R5");
  EXPECT_EQ(format(frame_of(CanFrame::kErrorFlag | kCanErrBusOff, 8), t_ns),
            "(1702839999.123456) can0 20000040#0000000000000000");
  EXPECT_EQ(format(frame_of(0x0AB, 1, {0x0F}), 0), "(0000000000.000000) can0 0AB#0F");
}

TEST(CandumpFormat, RefusesWhatDoesNotFit) {
  std::array<char, 16> small{};
  EXPECT_EQ(format_candump_line(frame_of(0x1, 8), 0, "can0", small.data(), small.size()), 0u);
  EXPECT_EQ(small[0], '\0');
  std::array<char, kCandumpLineMax> out{};
  EXPECT_EQ(format_candump_line(frame_of(0x1, 9), 0, "can0", out.data(), out.size()), 0u);
  // The longest classic line with a 15-character name fits.
  const CanFrame longest = frame_of(CanFrame::kExtendedFlag | 0x1FFFFFFF, 8);
  EXPECT_GT(format_candump_line(longest, INT64_MAX, "abcdefghijklmno", out.data(), out.size()), 0u);
}

TEST(CandumpParse, ReadsCandumpAndCanUtilsVariants) {
  CanFrame f;
  int64_t t_ns = 0;
  std::string ifname;
  ASSERT_TRUE(parse_candump_line("(1436509053.850870) vcan0 123#11.22.33", f, t_ns, ifname));
  EXPECT_EQ(f, frame_of(0x123, 3, {0x11, 0x22, 0x33}));
  EXPECT_EQ(t_ns, 1436509053'850870'000);
  EXPECT_EQ(ifname, "vcan0");
  ASSERT_TRUE(parse_candump_line("(1436509053.850870123) can1 12345678#R\n", f, t_ns, ifname));
  EXPECT_EQ(f, frame_of(CanFrame::kExtendedFlag | CanFrame::kRemoteFlag | 0x12345678, 0));
  EXPECT_EQ(t_ns, 1436509053'850870123);
  ASSERT_TRUE(parse_candump_line("(0.5) can0 7FF#r8 T", f, t_ns, ifname));  // candump -x direction suffix
  EXPECT_EQ(f, frame_of(CanFrame::kRemoteFlag | 0x7FF, 8));
  EXPECT_EQ(t_ns, 500'000'000);
  ASSERT_TRUE(parse_candump_line("(1.000000) can0 20000040#0000000000000000", f, t_ns, ifname));
  EXPECT_TRUE(f.error());
  EXPECT_FALSE(f.extended());
  ASSERT_TRUE(parse_candump_line("(1.000000) can0 001#", f, t_ns, ifname));
  EXPECT_EQ(f, frame_of(0x001, 0));

  for (const char* bad :
       {"", "can0 123#00", "(1.0) can0", "(1.0) can0 123##0112233", "(1.0) can0 12#00", "(1.0) can0 1234#00",
        "(1.0) can0 800#00", "(1.0) can0 123#0", "(1.0) can0 123#GG", "(1.0) can0 123#010203040506070809",
        "(1.0) can0 123#R9", "(x.0) can0 123#00", "(1.0)can0 123#00", "(1.0) can0 123#00 extra", "(1.0) can0 12345#00",
        "(1.0) can0 40000000#00"}) {
    EXPECT_FALSE(parse_candump_line(bad, f, t_ns, ifname)) << bad;
  }
}

// candump right-aligns the names of interfaces logged together to the longest one, so
// fields may be apart by more than one space.
TEST(CandumpParse, AcceptsRunsOfSpacesBetweenFields) {
  CanFrame f;
  int64_t t_ns = 0;
  std::string ifname;
  ASSERT_TRUE(parse_candump_line("(1.000000)  can0 123#0102", f, t_ns, ifname));
  EXPECT_EQ(f, frame_of(0x123, 2, {0x01, 0x02}));
  EXPECT_EQ(t_ns, 1'000'000'000);
  EXPECT_EQ(ifname, "can0");
  ASSERT_TRUE(parse_candump_line("(1.000001) vcan10 123#0102", f, t_ns, ifname));
  EXPECT_EQ(ifname, "vcan10");
  ASSERT_TRUE(parse_candump_line("(2.000000)    can1   12345678#R2   T", f, t_ns, ifname));
  EXPECT_EQ(f, frame_of(CanFrame::kExtendedFlag | CanFrame::kRemoteFlag | 0x12345678, 2));
  EXPECT_EQ(ifname, "can1");
  for (const char* bad : {"(1.0)  ", "(1.0)   can0", "(1.0)   can0   ", "(1.0)  can0  123#00  extra"}) {
    EXPECT_FALSE(parse_candump_line(bad, f, t_ns, ifname)) << bad;
  }
}

TEST(CandumpParse, ParseOfFormatIsIdentity) {
  rt::Rng rng(5);
  std::array<char, kCandumpLineMax> out{};
  for (int i = 0; i < 2000; ++i) {
    CanFrame f;
    const bool extended = rng.uniform() < 0.5;
    const bool remote = rng.uniform() < 0.1;
    f.id = extended ? (CanFrame::kExtendedFlag | static_cast<uint32_t>(rng.below(CanFrame::kExtendedMask + 1ull)))
                    : static_cast<uint32_t>(rng.below(CanFrame::kStandardMask + 1ull));
    if (remote) f.id |= CanFrame::kRemoteFlag;
    f.dlc = static_cast<uint8_t>(rng.below(9));
    if (!remote) {
      for (uint8_t k = 0; k < f.dlc; ++k) f.data[k] = static_cast<uint8_t>(rng.below(256));
    }
    const int64_t t_ns = static_cast<int64_t>(rng.below(4'000'000'000ull)) * rt::kNsPerUs * 1000 +
                         static_cast<int64_t>(rng.below(1'000'000)) * rt::kNsPerUs;
    const size_t n = format_candump_line(f, t_ns, "can0", out.data(), out.size());
    ASSERT_GT(n, 0u);
    CanFrame back;
    int64_t back_ns = 0;
    std::string ifname;
    ASSERT_TRUE(parse_candump_line({out.data(), n}, back, back_ns, ifname)) << out.data();
    EXPECT_EQ(back, f) << out.data();
    EXPECT_EQ(back_ns, t_ns) << out.data();
    EXPECT_EQ(ifname, "can0");
  }
}

// The frames a scripted exchange sends through the recorder (on loopback a) and gets
// back from the far side (b echoes each with id + 1), in the order the log must show.
struct Exchange {
  std::vector<CanFrame> expected;
};

Exchange run_exchange(CanLogRecorder& recorder, CanLoopback& loop, int rounds) {
  Exchange ex;
  for (int i = 0; i < rounds; ++i) {
    const auto dlc = static_cast<uint8_t>(i % 9);
    CanFrame f = frame_of((i % 3 == 0) ? (CanFrame::kExtendedFlag | (0x10000u + static_cast<uint32_t>(i)))
                                       : static_cast<uint32_t>(0x100 + i % 0x600),
                          dlc);
    if (i % 7 == 6) {
      f.id |= CanFrame::kRemoteFlag;
    } else {
      for (uint8_t k = 0; k < dlc; ++k) f.data[k] = static_cast<uint8_t>(i + k);
    }
    EXPECT_TRUE(recorder.send(f, kFarDeadlineNs).is_ok());
    ex.expected.push_back(f);
    CanRxFrame at_b;
    EXPECT_TRUE(loop.b().receive(at_b).is_ok());
    CanFrame reply = at_b.frame;
    reply.id += 1;
    EXPECT_TRUE(loop.b().send(reply, kFarDeadlineNs).is_ok());
    CanRxFrame back;
    EXPECT_TRUE(recorder.receive(back).is_ok());
    EXPECT_EQ(back.frame, reply);
    ex.expected.push_back(reply);
  }
  return ex;
}

TEST(CanLogRecorder, WritesTheFramesSentAndReceivedInOrder) {
  CanLoopback loop;
  CanLogRecorder recorder(loop.a());
  EXPECT_STREQ(recorder.name(), "loopback:a");
  const std::string path = temp_path("order.log");
  std::string error;
  ASSERT_TRUE(recorder.start(path, "can0", &error).is_ok()) << error;
  EXPECT_EQ(recorder.start(path, "can0", &error).code(), rt::StatusCode::kInvalidArgument);
  const int64_t begin_ns = realtime_now_ns();
  const Exchange ex = run_exchange(recorder, loop, 300);
  EXPECT_TRUE(recorder.send(frame_of(0x1, 0), 0).code() == rt::StatusCode::kCapacity);  // dropped: not logged
  // The writer thread drains on its own, before stop().
  for (int i = 0; i < 500 && recorder.lines_written() < ex.expected.size(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(recorder.lines_written(), ex.expected.size());
  recorder.stop();
  recorder.stop();  // idempotent
  const int64_t end_ns = realtime_now_ns();
  EXPECT_FALSE(recorder.recording());
  EXPECT_EQ(recorder.log_drops(), 0u);
  EXPECT_EQ(recorder.write_errors(), 0u);
  EXPECT_EQ(recorder.stats().tx_frames, 300u);  // forwarded to the inner bus

  const std::vector<std::string> lines = read_lines(path);
  ASSERT_EQ(lines.size(), ex.expected.size());
  int64_t previous_ns = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    CanFrame f;
    int64_t t_ns = 0;
    std::string ifname;
    ASSERT_TRUE(parse_candump_line(lines[i], f, t_ns, ifname)) << lines[i];
    EXPECT_EQ(f, ex.expected[i]) << "line " << i << ": " << lines[i];
    EXPECT_EQ(ifname, "can0");
    EXPECT_GE(t_ns, begin_ns / 1000 * 1000 - rt::ms_to_ns(2));
    EXPECT_LE(t_ns, end_ns);
    EXPECT_GE(t_ns + rt::ms_to_ns(1), previous_ns);  // the clocks' offset is sampled per frame
    previous_ns = t_ns;
  }
  // Not recording: frames pass through, nothing is queued.
  ASSERT_TRUE(recorder.send(frame_of(0x2, 0), kFarDeadlineNs).is_ok());
  EXPECT_EQ(read_lines(path).size(), ex.expected.size());
  std::filesystem::remove(path);
}

TEST(CanLogRecorder, EveryFrameIsWrittenOrCountedAsDropped) {
  CanLoopback loop;
  CanLogRecorder recorder(loop.a());
  const std::string path = temp_path("burst.log");
  ASSERT_TRUE(recorder.start(path, "can0", nullptr).is_ok());
  const Exchange ex = run_exchange(recorder, loop, 6000);  // 12000 frames, faster than one drain period
  recorder.stop();
  EXPECT_EQ(recorder.lines_written() + recorder.log_drops(), ex.expected.size());
  EXPECT_EQ(read_lines(path).size(), recorder.lines_written());
  std::filesystem::remove(path);
}

TEST(CanLogRecorder, StartReportsAnUnwritablePath) {
  CanLoopback loop;
  CanLogRecorder recorder(loop.a());
  std::string error;
  EXPECT_EQ(recorder.start("/nonexistent_dir_ahead/x.log", "can0", &error).code(), rt::StatusCode::kIoError);
  EXPECT_NE(error.find("/nonexistent_dir_ahead/x.log"), std::string::npos) << error;
  EXPECT_EQ(recorder.start(temp_path("bad.log"), "has space", &error).code(), rt::StatusCode::kInvalidArgument);
  EXPECT_FALSE(recorder.recording());
}

// python-can's reader (Debian's python3-can) reads what we write.
TEST(CanLogRecorder, PythonCanReadsTheLog) {
  if (std::system("/usr/bin/python3 -c 'import can' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-can is not installed for /usr/bin/python3 (Debian package python3-can)";
  }
  CanLoopback loop;
  CanLogRecorder recorder(loop.a());
  const std::string path = temp_path("python.log");
  ASSERT_TRUE(recorder.start(path, "can0", nullptr).is_ok());
  const Exchange ex = run_exchange(recorder, loop, 40);
  recorder.stop();

  const std::string command =
      "/usr/bin/python3 -c '"
      "import can, sys\n"
      "for m in can.CanutilsLogReader(sys.argv[1]):\n"
      "    print(\"%X %d %d %d %s\" % (m.arbitration_id, m.is_extended_id, m.is_remote_frame, m.dlc, "
      "bytes(m.data).hex().upper()))\n"
      "' " +
      path + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  std::array<char, 256> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) output += buf.data();
  ASSERT_EQ(pclose(pipe), 0) << output;

  std::ostringstream expected;
  for (const CanFrame& f : ex.expected) {
    char line[64];
    std::string hex;
    for (int k = 0; k < (f.remote() ? 0 : int{f.dlc}); ++k) {
      std::snprintf(line, sizeof line, "%02X", f.data[k]);
      hex += line;
    }
    std::snprintf(line, sizeof line, "%X %d %d %d ", f.identifier(), f.extended() ? 1 : 0, f.remote() ? 1 : 0,
                  int{f.dlc});
    expected << line << hex << "\n";
  }
  EXPECT_EQ(output, expected.str());
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ahead::hal
