// The LLM Brain's answer parser. Input: one byte (the number of options: 1 + the byte
// modulo kMaxPaths), then the answer text. Accepted: stop, or an option that exists, and
// the Brain's reason on one line within its bound; rejected: a reason, and the decision
// untouched.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "planning/llm/llm_policies.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const size_t options = 1 + data[0] % ahead::kMaxPaths;
  const std::string content(reinterpret_cast<const char*>(data + 1), size - 1);
  ahead::planning::BrainDecision out;
  out.context_id = 77;
  out.choice = 200;
  std::string why, reason = "stale";
  if (ahead::planning::parse_brain_answer(content, options, out, why, &reason)) {
    FUZZ_CHECK(out.kind == ahead::planning::BrainDecision::Kind::kStop ||
                   (out.kind == ahead::planning::BrainDecision::Kind::kPath && out.choice < options),
               content);
    FUZZ_CHECK(reason.size() <= ahead::planning::kMaxBrainReasonBytes, "reason too long");
    for (const char c : reason) FUZZ_CHECK(static_cast<unsigned char>(c) >= 0x20, "a control character in the reason");
  } else {
    FUZZ_CHECK(!why.empty(), content);
    FUZZ_CHECK(out.kind == ahead::planning::BrainDecision::Kind::kNone && out.choice == 200, "partial decision");
  }
  FUZZ_CHECK(out.context_id == 77, "the parser does not set the context");
  return 0;
}
