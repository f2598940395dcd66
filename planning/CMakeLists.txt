# ahead_planning: PRA, risk schema, Brain, Cerebellum, script pool, selector, backends.
add_library(ahead_planning INTERFACE)
target_link_libraries(ahead_planning INTERFACE ahead_rt)
