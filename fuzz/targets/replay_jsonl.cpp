// The planner replay file (JSONL, one exchange per line). Rejected: an error naming the
// source and line; accepted: a backend that answers, or refuses, any request.
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz/fuzz_check.hpp"
#include "planning/llm/llm_backend.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::planning;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> lines;
  for (size_t start = 0; start <= text.size();) {
    const size_t end = std::min(text.find('\n', start), text.size());
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  std::string error;
  const auto backend = make_replay_backend(lines, "fuzz", error);
  if (!backend) {
    FUZZ_CHECK(error.rfind("fuzz:", 0) == 0 && one_line(error), error);
    return 0;
  }
  LlmRequest request;
  request.planner_role = "brain";
  request.context_id = 1;
  request.messages = {{"user", "where next?", {}}};
  const LlmResponse r = backend->complete(request);
  FUZZ_CHECK(r.ok || r.error != LlmError::kNone, "a failed replay names its error");
  return 0;
}
