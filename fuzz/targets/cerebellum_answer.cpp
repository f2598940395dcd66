// The LLM Cerebellum's action-script parser. Accepted: every primitive inside the action
// space with a finite value in its range (validate_script), at most 16; rejected: a
// reason, and the script untouched.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "planning/llm/llm_policies.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::planning;
  const std::string content(reinterpret_cast<const char*>(data), size);
  Script out;
  out.push_back({Action::kWait, 1.0f});  // a sentinel a rejected answer must leave alone
  std::string why;
  if (parse_cerebellum_answer(content, out, why)) {
    FUZZ_CHECK(validate_script(out) == ScriptError::kNone, content);
    FUZZ_CHECK(!out.empty() && out.size() <= ahead::kMaxScriptPrimitives, content);
    for (const Primitive& p : out) FUZZ_CHECK(std::isfinite(p.value), content);
  } else {
    FUZZ_CHECK(!why.empty() && one_line(why), why);
    FUZZ_CHECK(out.size() == 1 && out[0].action == Action::kWait && out[0].value == 1.0f, "partial script: " + why);
  }
  return 0;
}
