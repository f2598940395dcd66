# ahead_planning: PRA, risk schema, Brain, Cerebellum, script pool, selector, and the
# reference agents. The LLM backends (the only networking and JSON) are in llm/.
add_library(ahead_planning
  action_script.cpp
  hierarchical_controller.cpp
  motion_executor.cpp
  offline_planner.cpp
  path_follower.cpp
  planner_workers.cpp
  pra.cpp
  pra_stage.cpp
  risk_compiler.cpp
  route_follower.cpp
  safety_reflex.cpp)
target_link_libraries(ahead_planning PUBLIC ahead_rt ahead_hal ahead_perception PRIVATE ahead_warnings)
add_subdirectory(llm)
