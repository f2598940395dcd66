# Test support: heap-operation counting by malloc interposition, page-fault counts.
# An OBJECT library so the interposed malloc is always linked into the test binary.
add_library(ahead_test_support OBJECT alloc_counter.cpp)
target_link_libraries(ahead_test_support PRIVATE ahead_warnings)
