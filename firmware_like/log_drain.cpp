#include "firmware_like/log_drain.hpp"

#include <chrono>
#include <exception>
#include <utility>

#include <fmt/args.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace ahead::firmware {
namespace {

spdlog::level::level_enum to_spdlog(rt::LogLevel level) {
  switch (level) {
    case rt::LogLevel::kTrace: return spdlog::level::trace;
    case rt::LogLevel::kDebug: return spdlog::level::debug;
    case rt::LogLevel::kInfo: return spdlog::level::info;
    case rt::LogLevel::kWarn: return spdlog::level::warn;
    case rt::LogLevel::kError: return spdlog::level::err;
    case rt::LogLevel::kOff: return spdlog::level::off;
  }
  return spdlog::level::err;
}

rt::LogLevel from_spdlog(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::trace: return rt::LogLevel::kTrace;
    case spdlog::level::debug: return rt::LogLevel::kDebug;
    case spdlog::level::info: return rt::LogLevel::kInfo;
    case spdlog::level::warn: return rt::LogLevel::kWarn;
    case spdlog::level::err:
    case spdlog::level::critical: return rt::LogLevel::kError;
    default: return rt::LogLevel::kOff;
  }
}

}  // namespace

std::string format_log_record(const rt::LogRecord& record) {
  fmt::dynamic_format_arg_store<fmt::format_context> args;
  for (size_t i = 0; i < record.arg_count && i < rt::kMaxLogArgs; ++i) {
    const rt::LogArg& a = record.args[i];
    switch (a.kind) {
      case rt::LogArg::Kind::kInt: args.push_back(a.i); break;
      case rt::LogArg::Kind::kReal: args.push_back(a.d); break;
      case rt::LogArg::Kind::kText: args.push_back(a.s ? a.s : "(null)"); break;
    }
  }
  return fmt::vformat(record.format ? record.format : "", args);
}

void LogDrain::start(rt::LogRing& ring, std::string source, std::shared_ptr<spdlog::logger> logger, int64_t poll_ns) {
  stop();
  ring_ = &ring;
  source_ = std::move(source);
  logger_ = logger ? std::move(logger) : spdlog::default_logger();
  poll_ns_ = poll_ns;
  ring.set_level(from_spdlog(logger_->level()));  // what would not be printed is not pushed
  {
    std::lock_guard lock(mutex_);
    stopping_ = false;
  }
  thread_ = std::thread([this] { run(); });
}

void LogDrain::stop() {
  if (thread_.joinable()) {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  drain();  // what the loop pushed after the thread's last pass
}

void LogDrain::run() {
  try {
    std::unique_lock lock(mutex_);
    while (!stopping_) {
      lock.unlock();
      drain();
      lock.lock();
      wake_.wait_for(lock, std::chrono::nanoseconds(poll_ns_), [this] { return stopping_; });
    }
  } catch (...) {
    // Nothing may escape a thread; stop() drains what is left on the caller's thread.
  }
}

size_t LogDrain::drain() {
  std::lock_guard lock(drain_mutex_);
  if (ring_ == nullptr || !logger_) return 0;
  size_t n = 0;
  rt::LogRecord record;
  while (ring_->pop(record)) {
    ++n;
    ++records_;
    try {
      logger_->log(to_spdlog(record.level), "{} t={:.3f} s: {}", source_, static_cast<double>(record.tick_ns) * 1e-9,
                   format_log_record(record));
    } catch (const std::exception& e) {
      ++format_errors_;
      try {
        logger_->error("{}: bad RT log record '{}': {}", source_, record.format ? record.format : "", e.what());
      } catch (...) {
      }
    } catch (...) {
      ++format_errors_;
    }
  }
  if (const uint64_t dropped = ring_->dropped(); dropped > drops_reported_) {
    try {
      logger_->warn("{}: {} RT log records dropped (ring full)", source_, dropped - drops_reported_);
    } catch (...) {
    }
    drops_reported_ = dropped;
  }
  return n;
}

}  // namespace ahead::firmware
