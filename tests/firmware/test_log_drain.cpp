// LogDrain: the loop's records reach spdlog in order, formatted, with the loop's drops
// reported once with their count; a bad record costs its line, not the thread.
#include <gtest/gtest.h>

#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/logger.h>
#include <spdlog/sinks/ostream_sink.h>

#include "firmware_like/log_drain.hpp"
#include "rt/log_ring.hpp"

namespace ahead::firmware {
namespace {

struct CapturedLog {
  std::ostringstream text;
  std::shared_ptr<spdlog::logger> logger;
  explicit CapturedLog(spdlog::level::level_enum level = spdlog::level::trace) {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(text);
    logger = std::make_shared<spdlog::logger>("test", sink);
    logger->set_pattern("%l|%v");
    logger->set_level(level);
  }
  std::vector<std::string> lines() const {
    std::vector<std::string> out;
    std::istringstream in(text.str());
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
  }
};

TEST(LogDrain, FormatsARecordWithItsSourceAndTickTime) {
  rt::LogRing ring;
  rt::LogRecord r;
  ring.set_level(rt::LogLevel::kTrace);
  ASSERT_TRUE(ring.push(rt::LogLevel::kWarn, 1'250'000'000, "stage {} over budget: {:.3f} ms > {:.3f} ms, {}", "scan",
                        7.25, 6.0, "result dropped"));
  ASSERT_TRUE(ring.push(rt::LogLevel::kDebug, 1'300'000'000, "fallback {}: no valid plan, waiting", 3));
  EXPECT_TRUE(ring.pop(r));
  EXPECT_EQ(format_log_record(r), "stage scan over budget: 7.250 ms > 6.000 ms, result dropped");

  CapturedLog log;
  LogDrain drain;
  drain.start(ring, "ahead builtin:doorway", log.logger);
  drain.stop();
  ASSERT_EQ(log.lines().size(), 1u) << log.text.str();
  EXPECT_EQ(log.lines()[0], "debug|ahead builtin:doorway t=1.300 s: fallback 3: no valid plan, waiting");
  EXPECT_EQ(drain.records(), 1u);
  EXPECT_EQ(drain.format_errors(), 0u);
}

TEST(LogDrain, TheThreadDrainsWhileTheLoopPushesAndReportsDropsOnceWithTheirCount) {
  rt::LogRing ring;
  CapturedLog log;
  LogDrain drain;
  drain.start(ring, "src", log.logger, 1'000'000);
  // More than the ring holds, faster than a 1 ms poll can drain it: some are dropped.
  constexpr int kRecords = 20'000;
  int pushed = 0;
  for (int i = 0; i < kRecords; ++i) pushed += ring.push(rt::LogLevel::kInfo, i, "record {}", i);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  for (int i = 0; i < 10; ++i) pushed += ring.push(rt::LogLevel::kInfo, kRecords + i, "record {}", kRecords + i);
  drain.stop();
  const uint64_t dropped = ring.dropped();
  EXPECT_EQ(static_cast<uint64_t>(pushed) + dropped, static_cast<uint64_t>(kRecords + 10));
  EXPECT_GT(dropped, 0u);
  EXPECT_EQ(drain.records(), static_cast<uint64_t>(pushed));
  EXPECT_EQ(drain.drops_reported(), dropped);
  // In order (each line's number larger than the one before), the drops in one or a few
  // lines with counts that add up, and the records after them still there.
  int64_t last = -1;
  uint64_t drops_in_lines = 0;
  for (const std::string& line : log.lines()) {
    if (line.rfind("warning|src: ", 0) == 0) {
      drops_in_lines += std::stoull(line.substr(13));
      EXPECT_NE(line.find("RT log records dropped (ring full)"), std::string::npos) << line;
      continue;
    }
    const size_t at = line.find("record ");
    ASSERT_NE(at, std::string::npos) << line;
    const int64_t n = std::stoll(line.substr(at + 7));
    EXPECT_GT(n, last) << line;
    last = n;
  }
  EXPECT_EQ(drops_in_lines, dropped);
  EXPECT_EQ(last, kRecords + 9);
}

TEST(LogDrain, ABadRecordCostsOneLineAndTheDrainGoesOn) {
  rt::LogRing ring;
  CapturedLog log;
  ASSERT_TRUE(ring.push(rt::LogLevel::kInfo, 0, "two {} {} for one argument", 1));
  ASSERT_TRUE(ring.push(rt::LogLevel::kInfo, 0, "bad spec {:q}", 1.0));
  ASSERT_TRUE(ring.push(rt::LogLevel::kInfo, 0, "fine {}", 2));
  LogDrain drain;
  drain.start(ring, "src", log.logger);
  drain.stop();
  EXPECT_EQ(drain.format_errors(), 2u);
  const std::vector<std::string> lines = log.lines();
  ASSERT_EQ(lines.size(), 3u) << log.text.str();
  EXPECT_EQ(lines[0].rfind("error|src: bad RT log record 'two {} {} for one argument'", 0), 0u) << lines[0];
  EXPECT_EQ(lines[2], "info|src t=0.000 s: fine 2");
}

TEST(LogDrain, TheRingGetsTheLoggersLevel) {
  rt::LogRing ring;
  CapturedLog log(spdlog::level::warn);
  LogDrain drain;
  drain.start(ring, "src", log.logger);
  EXPECT_FALSE(ring.enabled(rt::LogLevel::kInfo));  // not even pushed: the loop does less
  EXPECT_TRUE(ring.enabled(rt::LogLevel::kWarn));
  drain.stop();
}

}  // namespace
}  // namespace ahead::firmware
