# ahead_planning: PRA, risk schema, Brain, Cerebellum, script pool, selector, and the
# reference agents. The LLM backends (the only networking and JSON) are in llm/.
find_package(ZLIB REQUIRED)
add_library(ahead_planning
  action_script.cpp
  hierarchical_controller.cpp
  learned_pra.cpp
  learned_pra_weights.cpp
  motion_executor.cpp
  offline_planner.cpp
  path_follower.cpp
  planner_workers.cpp
  prompt_templates.cpp
  pra.cpp
  pra_dataset.cpp
  pra_stage.cpp
  risk_compiler.cpp
  route_follower.cpp
  safety_reflex.cpp
  sampling_planner.cpp)
set_source_files_properties(learned_pra.cpp PROPERTIES
  COMPILE_DEFINITIONS AHEAD_PRA_DEFAULT_WEIGHTS="${CMAKE_CURRENT_SOURCE_DIR}/weights/learned_pra.bin")
target_link_libraries(ahead_planning PUBLIC ahead_rt ahead_hal ahead_perception PRIVATE ZLIB::ZLIB ahead_warnings)

# The prompt templates, compiled in (planning/prompt_text.hpp in the build folder).
set(AHEAD_PROMPT_HEADER ${CMAKE_BINARY_DIR}/generated/planning/prompt_text.hpp)
add_custom_command(OUTPUT ${AHEAD_PROMPT_HEADER}
  COMMAND ${CMAKE_COMMAND} -DBRAIN=${CMAKE_CURRENT_SOURCE_DIR}/prompts/brain.txt
          -DCEREBELLUM=${CMAKE_CURRENT_SOURCE_DIR}/prompts/cerebellum.txt -DOUTPUT=${AHEAD_PROMPT_HEADER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/prompts/embed.cmake
  DEPENDS prompts/brain.txt prompts/cerebellum.txt prompts/embed.cmake
  COMMENT "Embedding the prompt templates")
target_sources(ahead_planning PRIVATE ${AHEAD_PROMPT_HEADER})
target_include_directories(ahead_planning PRIVATE ${CMAKE_BINARY_DIR}/generated)
add_subdirectory(llm)
