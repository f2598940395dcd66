# Planning: PRA and risk compiler, the action space and script parser, the offline and
# LLM planner policies (on a fake backend) and their prompts (golden files in golden/),
# the motion executor, path follower and safety reflex, the sampling planner. The script
# pool / decision word stress test is its own target and runs again under
# ThreadSanitizer (label tsan).
find_package(nlohmann_json 3 REQUIRED)
ahead_add_test(planning_unit_tests
  SOURCES test_pra.cpp test_action_script.cpp test_llm_policies.cpp test_offline_planner.cpp test_controller.cpp
          test_hierarchical_controller.cpp
          test_sampling_planner.cpp
  LIBS ahead_planning ahead_llm ahead_perception ahead_sim_hal opencv_imgcodecs nlohmann_json::nlohmann_json Threads::Threads
  LABELS unit)
target_compile_definitions(planning_unit_tests PRIVATE AHEAD_PLANNING_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")

ahead_add_test(planning_script_pool_stress_tests
  SOURCES test_script_pool_stress.cpp
  LIBS ahead_planning Threads::Threads
  LABELS tsan)

# The learned PRA: weights file, Eigen network, parity with the training tool's golden
# vectors (committed beside the weights: no LibTorch needed).
ahead_add_test(learned_pra_tests
  SOURCES test_learned_pra.cpp $<TARGET_OBJECTS:ahead_test_support>
  LIBS ahead_planning ahead_perception
  LABELS unit)
target_compile_definitions(learned_pra_tests PRIVATE
  AHEAD_PRA_GOLDEN="${CMAKE_SOURCE_DIR}/planning/weights/learned_pra_golden.bin")
