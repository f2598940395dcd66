// LogRing: how the real-time loop logs without logging (DESIGN.md section 5). The loop
// thread never formats or writes a line: it pushes a fixed-size record (level, a static
// fmt-style format, up to five arguments, the tick time) into an SpscRing, and a non-RT
// thread drains and formats it (firmware_like/log_drain.hpp). push() is wait-free and
// allocation-free; a full ring drops the record and counts the drop. One producer
// thread (the loop), one consumer (the drain).
#pragma once

#include <array>
#include <atomic>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "rt/spsc_ring.hpp"

namespace ahead::rt {

enum class LogLevel : uint8_t { kTrace, kDebug, kInfo, kWarn, kError, kOff };

// One argument of a record: an integer, a real, or a string with static storage.
struct LogArg {
  enum class Kind : uint8_t { kInt, kReal, kText };
  Kind kind = Kind::kInt;
  union {
    int64_t i = 0;
    double d;
    const char* s;
  };
};

template <typename T>
constexpr LogArg to_log_arg(T value) noexcept {
  LogArg a;
  if constexpr (std::is_same_v<T, const char*> || std::is_same_v<T, char*>) {
    a.kind = LogArg::Kind::kText;
    a.s = value;
  } else if constexpr (std::is_floating_point_v<T>) {
    a.kind = LogArg::Kind::kReal;
    a.d = static_cast<double>(value);
  } else {
    static_assert(std::is_integral_v<T> || std::is_enum_v<T>, "log arguments: integers, reals, static strings");
    a.kind = LogArg::Kind::kInt;
    a.i = static_cast<int64_t>(value);
  }
  return a;
}

inline constexpr size_t kMaxLogArgs = 5;

struct LogRecord {
  int64_t tick_ns = 0;      // the tick's release time (schedule clock)
  const char* format = "";  // static storage; fmt syntax, one {} per argument
  std::array<LogArg, kMaxLogArgs> args{};
  uint8_t arg_count = 0;
  LogLevel level = LogLevel::kInfo;
};
static_assert(std::is_trivially_copyable_v<LogRecord>);

class LogRing {
 public:
  static constexpr size_t kCapacity = 256;  // ~20 KiB; the drain empties it every 10 ms

  // Records below this level are not pushed at all (set-up time, or by the drain).
  void set_level(LogLevel min_level) noexcept { level_.store(min_level, std::memory_order_relaxed); }
  bool enabled(LogLevel level) const noexcept {
    return level != LogLevel::kOff && level >= level_.load(std::memory_order_relaxed);
  }

  // Loop thread. false when the level is off or the ring is full (counted in dropped()).
  template <typename... Args>
  bool push(LogLevel level, int64_t tick_ns, const char* format, Args... args) noexcept {
    static_assert(sizeof...(Args) <= kMaxLogArgs, "at most kMaxLogArgs arguments");
    if (!enabled(level)) return false;
    LogRecord r;
    r.tick_ns = tick_ns;
    r.format = format;
    r.args = {to_log_arg(args)...};
    r.arg_count = static_cast<uint8_t>(sizeof...(Args));
    r.level = level;
    return ring_.try_push(r);
  }

  // Drain thread.
  bool pop(LogRecord& out) noexcept { return ring_.try_pop(out); }
  uint64_t dropped() const noexcept { return ring_.dropped(); }

 private:
  SpscRing<LogRecord, kCapacity> ring_;
  std::atomic<LogLevel> level_{LogLevel::kInfo};
  static_assert(std::atomic<LogLevel>::is_always_lock_free);
};

}  // namespace ahead::rt
