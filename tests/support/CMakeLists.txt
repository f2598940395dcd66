# Test support: heap-operation counting by malloc interposition (rt/heap_ops.cpp), page
# faults. An OBJECT library so the interposed malloc is always linked into the test binary.
add_library(ahead_test_support OBJECT ${CMAKE_SOURCE_DIR}/rt/heap_ops.cpp)
target_link_libraries(ahead_test_support PRIVATE ahead_warnings)
