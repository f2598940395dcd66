// Real-time setup of the calling thread and process: lock memory, prefault stack and
// heap, SCHED_FIFO, CPU affinity. Every step reports honestly whether it took effect;
// in a container most are refused, and then the loop runs anyway (never aborts).
#pragma once

#include <sched.h>

#include <cstddef>

#include "rt/fixed_string.hpp"

namespace ahead::rt {

struct RtSetupRequest {
  bool lock_memory = true;                   // mlockall(MCL_CURRENT | MCL_FUTURE)
  size_t prefault_stack_bytes = 512 * 1024;  // touched on the calling thread's stack
  size_t prefault_heap_bytes = 16 << 20;     // touched, then kept by malloc (no trim)
  int fifo_priority = 80;                    // SCHED_FIFO 1..99; 0 = leave the policy
  int cpu = -1;                              // pin to this CPU; -1 = leave affinity
};

struct RtSetupStep {
  bool requested = false;
  bool took_effect = false;
  FixedString<95> detail;  // why not, or what was done
};

struct RtSetupReport {
  RtSetupStep memory_lock;
  RtSetupStep stack_prefault;
  RtSetupStep heap_prefault;
  RtSetupStep fifo_scheduling;
  RtSetupStep cpu_affinity;
  cpu_set_t previous_affinity{};  // restored by release_rt_setup() when the pinning took effect
  bool all_requested_took_effect() const noexcept;
};

// Applies the request to the calling thread (call it on the loop thread).
RtSetupReport apply_rt_setup(const RtSetupRequest& request) noexcept;
// Undoes what can be undone (scheduling back to SCHED_OTHER, munlockall).
void release_rt_setup(const RtSetupReport& report) noexcept;

struct KernelInfo {
  FixedString<127> release;  // uname -r
  FixedString<127> version;  // uname -v
  bool preempt_rt = false;   // /sys/kernel/realtime or PREEMPT_RT in the version string
};
KernelInfo read_kernel_info() noexcept;

}  // namespace ahead::rt
