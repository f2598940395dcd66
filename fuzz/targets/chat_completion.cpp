// The chat-completions response envelope (what an OpenAI-compatible server sends back).
// Accepted: ok, no error; rejected: an error code and a one-line detail (it is logged).
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "planning/llm/llm_backend.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::planning;
  const std::string body(reinterpret_cast<const char*>(data), size);
  const LlmResponse r = parse_chat_completion(body);
  if (r.ok) {
    FUZZ_CHECK(r.error == LlmError::kNone, body);
  } else {
    FUZZ_CHECK(r.error != LlmError::kNone, body);
    FUZZ_CHECK(!r.detail.empty() && one_line(r.detail), r.detail);
    FUZZ_CHECK(r.detail.size() < 400, "a detail is an excerpt, not the body");
  }
  return 0;
}
