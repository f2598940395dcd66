#include "sim_hal/base_emulator.hpp"

#include <time.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "rt/clock.hpp"

namespace ahead::sim {
namespace agilex = hal::agilex;
namespace {

constexpr int kMaxFramesPerTick = 256;  // bounds one period's receive work

struct FileCloser {
  void operator()(FILE* f) const { std::fclose(f); }
};

const char* mode_name(agilex::ControlMode mode) { return mode == agilex::ControlMode::kCan ? "can" : "standby"; }

// What the log compares tick to tick.
struct Observed {
  agilex::ControlMode mode = agilex::ControlMode::kStandby;
  uint16_t fault_bits = 0;
  bool moving = false;
  uint64_t valid_commands = 0;
};

void log_counters(FILE* log, const BaseFirmware& fw) {
  const BaseFirmwareCounters& c = fw.counters();
  std::fprintf(log,
               "\"frames\":%llu,\"valid_commands\":%llu,\"bad_checksum\":%llu,\"bad_length\":%llu,"
               "\"repeated_counter\":%llu,\"ignored_in_standby\":%llu,\"ignored_in_fault\":%llu,\"other_ids\":%llu,"
               "\"lost_contact\":%llu,\"clears\":%llu,\"max_abs_linear_mmps\":%d,\"max_abs_angular_mradps\":%d",
               static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.valid_commands),
               static_cast<unsigned long long>(c.bad_checksum), static_cast<unsigned long long>(c.bad_length),
               static_cast<unsigned long long>(c.repeated_counter),
               static_cast<unsigned long long>(c.ignored_in_standby),
               static_cast<unsigned long long>(c.ignored_in_fault), static_cast<unsigned long long>(c.other_ids),
               static_cast<unsigned long long>(c.lost_contact), static_cast<unsigned long long>(c.clears),
               c.max_abs_linear_mmps, c.max_abs_angular_mradps);
}

void log_events(FILE* log, const BaseFirmware& fw, Observed& seen) {
  const long long t = static_cast<long long>(fw.time_ms());
  if (fw.mode() != seen.mode) {
    std::fprintf(log, "{\"t_ms\":%lld,\"event\":\"mode\",\"mode\":\"%s\"}\n", t, mode_name(fw.mode()));
  }
  if (seen.valid_commands == 0 && fw.counters().valid_commands > 0) {
    std::fprintf(log, "{\"t_ms\":%lld,\"event\":\"first_command\"}\n", t);
  }
  const uint16_t latched = fw.fault_bits() & ~seen.fault_bits;
  if ((latched & agilex::kFaultLostContact) != 0) {
    std::fprintf(log,
                 "{\"t_ms\":%lld,\"event\":\"lost_contact\",\"last_command_ms\":%lld,\"target_linear_mmps\":%d,"
                 "\"target_angular_mradps\":%d,\"linear_mmps\":%d}\n",
                 t, static_cast<long long>(fw.last_valid_command_ms()), fw.target_linear_mmps(),
                 fw.target_angular_mradps(), fw.linear_mmps());
  }
  if (seen.fault_bits != 0 && fw.fault_bits() == 0) std::fprintf(log, "{\"t_ms\":%lld,\"event\":\"cleared\"}\n", t);
  const bool moving = fw.linear_mmps() != 0 || fw.angular_mradps() != 0;
  if (seen.moving && !moving) {
    std::fprintf(log, "{\"t_ms\":%lld,\"event\":\"stopped\",\"fault_bits\":%u,\"mode\":\"%s\"}\n", t,
                 static_cast<unsigned>(fw.fault_bits()), mode_name(fw.mode()));
  }
  seen = {fw.mode(), fw.fault_bits(), moving, fw.counters().valid_commands};
}

void sleep_until(int64_t deadline_ns) {
  const timespec ts{static_cast<time_t>(deadline_ns / 1'000'000'000), static_cast<long>(deadline_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

bool run_base_emulator(hal::CanBus& bus, const BaseEmulatorOptions& options, BaseEmulatorResult& out,
                       std::string& error) {
  std::unique_ptr<FILE, FileCloser> log;
  if (!options.log_path.empty()) {
    log.reset(std::fopen(options.log_path.c_str(), "w"));
    if (!log) {
      error = "cannot write the log " + options.log_path + ": " + std::strerror(errno);
      return false;
    }
    std::setvbuf(log.get(), nullptr, _IOLBF, 0);  // one line at a time: a killed run keeps its log
  }
  BaseFirmware fw;
  fw.configure(options.firmware);
  out = BaseEmulatorResult{};
  const int64_t period_ns = static_cast<int64_t>(options.firmware.loop_period_us) * 1000;
  const int64_t start_ns = rt::monotonic_now_ns();
  if (log) {
    std::fprintf(log.get(),
                 "{\"t_ms\":0,\"event\":\"start\",\"bus\":\"%s\",\"period_us\":%d,\"command_timeout_ms\":%d}\n",
                 bus.name(), options.firmware.loop_period_us, options.firmware.command_timeout_ms);
  }
  Observed seen;
  std::array<hal::CanFrame, BaseFirmware::kMaxFramesPerTick> frames;
  int64_t next_ns = start_ns + period_ns;
  int64_t next_status_ms = 1000;
  while (options.stop == nullptr || options.stop->load() == 0) {
    if (options.duration_ns >= 0 && next_ns - start_ns > options.duration_ns) break;
    sleep_until(next_ns);
    hal::CanRxFrame rx;
    for (int i = 0; i < kMaxFramesPerTick && bus.receive(rx); ++i) fw.on_frame(rx.frame);
    // Keep the absolute schedule; a late wake-up runs the periods it missed (counted), so
    // the firmware's time, and its watchdog, stay wall time.
    bool late = false;
    do {
      if (late) ++out.cycle_slips;
      const int n = fw.tick(frames);
      for (int i = 0; i < n; ++i) {
        if (bus.send(frames[static_cast<size_t>(i)], next_ns + period_ns)) ++out.frames_sent;
      }
      ++out.ticks;
      if (log) {
        log_events(log.get(), fw, seen);
        if (fw.time_ms() >= next_status_ms) {
          std::fprintf(log.get(),
                       "{\"t_ms\":%lld,\"event\":\"status\",\"mode\":\"%s\",\"fault_bits\":%u,\"linear_mmps\":%d,"
                       "\"angular_mradps\":%d,",
                       static_cast<long long>(fw.time_ms()), mode_name(fw.mode()),
                       static_cast<unsigned>(fw.fault_bits()), fw.linear_mmps(), fw.angular_mradps());
          log_counters(log.get(), fw);
          std::fprintf(log.get(), "}\n");
          next_status_ms += 1000;
        }
      }
      next_ns += period_ns;
      late = true;
    } while (next_ns <= rt::monotonic_now_ns());
  }
  out.counters = fw.counters();
  out.run_s = static_cast<double>(rt::monotonic_now_ns() - start_ns) * 1e-9;
  if (log) {
    std::fprintf(log.get(), "{\"t_ms\":%lld,\"event\":\"exit\",\"ticks\":%llu,\"cycle_slips\":%llu,",
                 static_cast<long long>(fw.time_ms()), static_cast<unsigned long long>(out.ticks),
                 static_cast<unsigned long long>(out.cycle_slips));
    log_counters(log.get(), fw);
    std::fprintf(log.get(), "}\n");
  }
  return true;
}

}  // namespace ahead::sim
