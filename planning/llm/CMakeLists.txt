# ahead_llm: the LLM backends behind planning/llm/llm_backend.hpp: the OpenAI-compatible
# client (libcurl, one I/O thread), the JSONL recording wrapper and the replay backend.
find_package(CURL REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(ahead_llm STATIC
  llm_backend.cpp
  llm_policies.cpp
  openai_backend.cpp
  replay_backend.cpp)
target_link_libraries(ahead_llm
  PUBLIC ahead_planning
  PRIVATE CURL::libcurl opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads ahead_warnings)
