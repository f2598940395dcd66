// Counts heap operations (malloc family, and so operator new/delete) made by the calling
// thread, by interposing malloc/free in the binary that links the ahead_heap_ops object
// library (the tests, and `ahead` for `ahead bench latency`); page faults of the calling
// thread. The proof behind "the loop allocates nothing after activate()". Not available
// in sanitizer builds (their own allocator replaces malloc): callers check
// allocation_counting_supported().
#pragma once

#include <cstdint>

namespace ahead::rt {

struct HeapOps {
  uint64_t allocations = 0;  // malloc, calloc, realloc, aligned allocations
  uint64_t frees = 0;
};

bool allocation_counting_supported() noexcept;
// Resets this thread's counters and starts counting.
void start_counting_heap_ops() noexcept;
// Stops counting on this thread and returns what was counted since the start.
HeapOps stop_counting_heap_ops() noexcept;

struct PageFaults {
  long minor = 0;
  long major = 0;  // needed I/O: never on a locked, prefaulted loop
};
// The calling thread's page faults so far (getrusage RUSAGE_THREAD).
PageFaults thread_page_faults() noexcept;
long thread_minor_page_faults() noexcept;

}  // namespace ahead::rt
