# ahead_planning: PRA, risk schema, Brain, Cerebellum, script pool, selector, backends,
# and the reference agents.
add_library(ahead_planning
  route_follower.cpp)
target_link_libraries(ahead_planning PUBLIC ahead_rt ahead_hal PRIVATE ahead_warnings)
add_subdirectory(llm)
