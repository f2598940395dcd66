// Counts heap operations (malloc family, and so operator new/delete) made by the calling
// thread, by interposing malloc/free in the test binary. The proof behind "the loop
// allocates nothing after activate()". Not available in sanitizer builds (their own
// allocator replaces malloc): tests check allocation_counting_supported() and skip.
#pragma once

#include <cstdint>

namespace ahead::test {

struct HeapOps {
  uint64_t allocations = 0;  // malloc, calloc, realloc, aligned allocations
  uint64_t frees = 0;
};

bool allocation_counting_supported() noexcept;
// Resets this thread's counters and starts counting.
void start_counting_heap_ops() noexcept;
// Stops counting on this thread and returns what was counted since the start.
HeapOps stop_counting_heap_ops() noexcept;

// Minor page faults of the calling thread so far (getrusage RUSAGE_THREAD).
long thread_minor_page_faults() noexcept;

}  // namespace ahead::test
