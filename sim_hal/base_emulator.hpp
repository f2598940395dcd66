// The emulated base's process loop (`ahead base-emulator`): the firmware core
// (base_firmware.hpp) on a fixed-rate loop (absolute deadlines on CLOCK_MONOTONIC) over a
// CAN bus. Each period: every frame waiting -> the firmware, one firmware tick, its frames
// -> the bus. An optional event log (JSON lines, flushed per line so it survives a kill)
// records what a test or an operator needs: mode changes, the first command, the
// lost-contact latch (with the time since the last valid command), the plant coming to
// rest, clears, a status line every second, the counters at exit.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "hal/can.hpp"
#include "sim_hal/base_firmware.hpp"

namespace ahead::sim {

struct BaseEmulatorOptions {
  BaseFirmwareParams firmware;
  std::string log_path;                    // JSON lines; empty: none
  int64_t duration_ns = -1;                // stop after this long (-1: until *stop)
  const std::atomic<int>* stop = nullptr;  // set (a signal handler) to end the loop
};

struct BaseEmulatorResult {
  BaseFirmwareCounters counters;
  uint64_t ticks = 0;
  uint64_t cycle_slips = 0;  // periods skipped because a tick ran late
  uint64_t frames_sent = 0;
  double run_s = 0.0;
};

// false with a one-line error when the log cannot be opened; otherwise runs until the
// duration ends or *stop is set.
[[nodiscard]] bool run_base_emulator(hal::CanBus& bus, const BaseEmulatorOptions& options, BaseEmulatorResult& out,
                                     std::string& error);

}  // namespace ahead::sim
