#include "rt/heap_ops.hpp"

#include <sys/resource.h>

#include <cstddef>

namespace ahead::rt {
namespace {
// initial-exec TLS: plain words in the static TLS block, no allocation on first use.
[[gnu::tls_model("initial-exec")]] thread_local bool t_counting = false;
[[gnu::tls_model("initial-exec")]] thread_local uint64_t t_allocations = 0;
[[gnu::tls_model("initial-exec")]] thread_local uint64_t t_frees = 0;
}  // namespace

void start_counting_heap_ops() noexcept {
  t_allocations = 0;
  t_frees = 0;
  t_counting = true;
}

HeapOps stop_counting_heap_ops() noexcept {
  t_counting = false;
  return {t_allocations, t_frees};
}

long thread_minor_page_faults() noexcept { return thread_page_faults().minor; }

PageFaults thread_page_faults() noexcept {
  rusage usage{};
  getrusage(RUSAGE_THREAD, &usage);
  return {usage.ru_minflt, usage.ru_majflt};
}

#ifdef AHEAD_SANITIZED
bool allocation_counting_supported() noexcept { return false; }
}  // namespace ahead::rt
#else
bool allocation_counting_supported() noexcept { return true; }
}  // namespace ahead::rt

// NOLINTBEGIN: glibc's own entry points and the C allocation interface, by their names.
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* ptr, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* ptr);

void* malloc(size_t size) {
  if (ahead::rt::t_counting) ++ahead::rt::t_allocations;
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) {
  if (ahead::rt::t_counting) ++ahead::rt::t_allocations;
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, size_t size) {
  if (ahead::rt::t_counting) ++ahead::rt::t_allocations;
  return __libc_realloc(ptr, size);
}
void* memalign(size_t alignment, size_t size) {
  if (ahead::rt::t_counting) ++ahead::rt::t_allocations;
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) { return memalign(alignment, size); }
int posix_memalign(void** out, size_t alignment, size_t size) {
  void* p = memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void free(void* ptr) {
  if (ptr != nullptr && ahead::rt::t_counting) ++ahead::rt::t_frees;
  __libc_free(ptr);
}
// NOLINTEND
}  // extern "C"
#endif
