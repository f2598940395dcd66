#include "rt/rt_setup.hpp"

#include <alloca.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace ahead::rt {
namespace {

void set_errno_detail(RtSetupStep& step, const char* what, int error) {
  step.detail.assign(what);
  step.detail.appendf(": %s", std::strerror(error));
}

// Separate frame so the compiler cannot elide the touched stack area.
__attribute__((noinline)) void touch_stack(size_t bytes) {
  const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  volatile char* area = static_cast<volatile char*>(alloca(bytes));
  for (size_t i = 0; i < bytes; i += page) area[i] = 0;
}

}  // namespace

bool RtSetupReport::all_requested_took_effect() const noexcept {
  for (const RtSetupStep* s : {&memory_lock, &stack_prefault, &heap_prefault, &fifo_scheduling, &cpu_affinity}) {
    if (s->requested && !s->took_effect) return false;
  }
  return true;
}

RtSetupReport apply_rt_setup(const RtSetupRequest& request) noexcept {
  RtSetupReport report;

  report.memory_lock.requested = request.lock_memory;
  if (request.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      report.memory_lock.took_effect = true;
      report.memory_lock.detail.assign("mlockall(MCL_CURRENT|MCL_FUTURE)");
    } else {
      set_errno_detail(report.memory_lock, "mlockall refused", errno);
    }
  } else {
    report.memory_lock.detail.assign("not requested");
  }

  report.heap_prefault.requested = request.prefault_heap_bytes > 0;
  if (request.prefault_heap_bytes > 0) {
    // Keep freed memory in the heap (no trimming, no mmap for big blocks) so the
    // pages touched here serve later allocations without new page faults.
    const bool tuned = mallopt(M_TRIM_THRESHOLD, -1) == 1 && mallopt(M_MMAP_MAX, 0) == 1;
    const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
    auto* block = static_cast<volatile char*>(std::malloc(request.prefault_heap_bytes));
    if (block != nullptr && tuned) {
      for (size_t i = 0; i < request.prefault_heap_bytes; i += page) block[i] = 0;
      std::free(const_cast<char*>(block));
      report.heap_prefault.took_effect = true;
      report.heap_prefault.detail.appendf("%zu KiB touched and kept", request.prefault_heap_bytes / 1024);
    } else {
      std::free(const_cast<char*>(block));
      report.heap_prefault.detail.assign(tuned ? "malloc failed" : "mallopt refused");
    }
  } else {
    report.heap_prefault.detail.assign("not requested");
  }

  report.stack_prefault.requested = request.prefault_stack_bytes > 0;
  if (request.prefault_stack_bytes > 0) {
    pthread_attr_t attr;
    size_t stack_size = 0;
    if (pthread_getattr_np(pthread_self(), &attr) == 0) {
      pthread_attr_getstacksize(&attr, &stack_size);
      pthread_attr_destroy(&attr);
    }
    // Leave 64 KiB of head room for the frames already on the stack.
    const size_t headroom = 64 * 1024;
    if (stack_size > headroom && request.prefault_stack_bytes <= stack_size - headroom) {
      touch_stack(request.prefault_stack_bytes);
      report.stack_prefault.took_effect = true;
      report.stack_prefault.detail.appendf("%zu KiB touched", request.prefault_stack_bytes / 1024);
    } else {
      report.stack_prefault.detail.appendf("stack of %zu KiB too small", stack_size / 1024);
    }
  } else {
    report.stack_prefault.detail.assign("not requested");
  }

  report.fifo_scheduling.requested = request.fifo_priority > 0;
  if (request.fifo_priority > 0) {
    sched_param param{};
    param.sched_priority = request.fifo_priority;
    const int error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    if (error == 0) {
      report.fifo_scheduling.took_effect = true;
      report.fifo_scheduling.detail.appendf("SCHED_FIFO priority %d", request.fifo_priority);
    } else {
      set_errno_detail(report.fifo_scheduling, "SCHED_FIFO refused", error);
    }
  } else {
    report.fifo_scheduling.detail.assign("not requested");
  }

  report.cpu_affinity.requested = request.cpu >= 0;
  if (request.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(request.cpu, &set);
    (void)pthread_getaffinity_np(pthread_self(), sizeof(report.previous_affinity), &report.previous_affinity);
    const int error = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (error == 0) {
      report.cpu_affinity.took_effect = true;
      report.cpu_affinity.detail.appendf("pinned to CPU %d", request.cpu);
    } else {
      set_errno_detail(report.cpu_affinity, "affinity refused", error);
    }
  } else {
    report.cpu_affinity.detail.assign("not requested");
  }
  return report;
}

void release_rt_setup(const RtSetupReport& report) noexcept {
  if (report.fifo_scheduling.took_effect) {
    sched_param param{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &param);
  }
  if (report.memory_lock.took_effect) munlockall();
  // Threads started later by this one (the next episode's workers) must not inherit the pin.
  if (report.cpu_affinity.took_effect) {
    (void)pthread_setaffinity_np(pthread_self(), sizeof(report.previous_affinity), &report.previous_affinity);
  }
}

KernelInfo read_kernel_info() noexcept {
  KernelInfo info;
  utsname name{};
  if (uname(&name) == 0) {
    info.release.assign(name.release);
    info.version.assign(name.version);
    info.preempt_rt = std::strstr(name.version, "PREEMPT_RT") != nullptr;
  }
  if (FILE* f = std::fopen("/sys/kernel/realtime", "r")) {
    int flag = 0;
    if (std::fscanf(f, "%d", &flag) == 1 && flag == 1) info.preempt_rt = true;
    std::fclose(f);
  }
  return info;
}

}  // namespace ahead::rt
