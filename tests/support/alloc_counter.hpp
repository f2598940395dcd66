// The tests' names for the heap-operation and page-fault counters (rt/heap_ops.hpp;
// the interposed malloc comes with the ahead_test_support object library).
#pragma once

#include "rt/heap_ops.hpp"

namespace ahead::test {

using rt::allocation_counting_supported;
using rt::HeapOps;
using rt::start_counting_heap_ops;
using rt::stop_counting_heap_ops;
using rt::thread_minor_page_faults;

}  // namespace ahead::test
