// The YAML configuration. Rejected: an error naming the source, and the parameters as
// they were; accepted: a configuration whose dump reads back to itself.
#include <cstdint>
#include <string>

#include "firmware_like/config.hpp"
#include "fuzz/fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::firmware;
  static const std::string defaults = dump_config(Parameters{}, false);
  const std::string text(reinterpret_cast<const char*>(data), size);
  Parameters p;
  std::string error;
  if (!apply_config_text(text, "fuzz", p, error)) {
    FUZZ_CHECK(error.rfind("fuzz", 0) == 0 && one_line(error), error);
    FUZZ_CHECK(dump_config(p, false) == defaults, "a rejected file changed parameters: " + error);
    return 0;
  }
  const std::string dumped = dump_config(p, false);
  Parameters again;
  FUZZ_CHECK(apply_config_text(dumped, "dump", again, error), error);
  FUZZ_CHECK(dump_config(again, false) == dumped, "the dump does not read back to itself");
  return 0;
}
