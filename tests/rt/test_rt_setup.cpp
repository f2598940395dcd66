// RT setup reports what really happened and never aborts.
#include <gtest/gtest.h>

#include <sched.h>

#include <fstream>
#include <string>
#include <thread>

#include "rt/rt_setup.hpp"

namespace ahead::rt {
namespace {

long locked_kib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmLck:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

TEST(RtSetup, ReportMatchesTheThreadsRealState) {
  std::thread t([] {
    RtSetupRequest request;
    request.fifo_priority = 10;
    request.cpu = 0;
    request.prefault_heap_bytes = 1 << 20;
    const RtSetupReport report = apply_rt_setup(request);
    EXPECT_TRUE(report.fifo_scheduling.requested);
    EXPECT_EQ(report.fifo_scheduling.took_effect, sched_getscheduler(0) == SCHED_FIFO);
    cpu_set_t set;
    ASSERT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
    EXPECT_EQ(report.cpu_affinity.took_effect, CPU_COUNT(&set) == 1 && CPU_ISSET(0, &set));
#ifndef __SANITIZE_ADDRESS__  // ASan intercepts mlockall as a no-op that returns 0
    if (report.memory_lock.took_effect) {
      EXPECT_GT(locked_kib(), 0);
    }
#endif
    EXPECT_TRUE(report.stack_prefault.took_effect) << report.stack_prefault.detail.c_str();
    for (const RtSetupStep* s : {&report.memory_lock, &report.stack_prefault, &report.heap_prefault,
                                 &report.fifo_scheduling, &report.cpu_affinity}) {
      EXPECT_FALSE(s->detail.empty());
    }
    release_rt_setup(report);
    EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
    if (report.memory_lock.took_effect) {
      EXPECT_EQ(locked_kib(), 0);
    }
  });
  t.join();
}

TEST(RtSetup, NothingRequestedChangesNothing) {
  RtSetupRequest request{
      .lock_memory = false, .prefault_stack_bytes = 0, .prefault_heap_bytes = 0, .fifo_priority = 0, .cpu = -1};
  const RtSetupReport report = apply_rt_setup(request);
  EXPECT_TRUE(report.all_requested_took_effect());
  EXPECT_FALSE(report.memory_lock.requested);
  EXPECT_FALSE(report.fifo_scheduling.took_effect);
}

TEST(RtSetup, KernelInfoIsRead) {
  const KernelInfo info = read_kernel_info();
  EXPECT_FALSE(info.release.empty());
}

}  // namespace
}  // namespace ahead::rt
