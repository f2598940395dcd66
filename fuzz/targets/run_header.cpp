// A run recording's header (YAML; firmware_like/run_replay.hpp). Rejected: an error;
// accepted: a header that writes back and reads to the same.
#include <cstdint>
#include <string>

#include "firmware_like/run_replay.hpp"
#include "fuzz/fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::firmware;
  const std::string yaml(reinterpret_cast<const char*>(data), size);
  RunHeader header;
  std::string error;
  if (!parse_run_header(yaml, header, error)) {
    FUZZ_CHECK(!error.empty(), "a rejected header says why");
    return 0;
  }
  const std::string written = run_header_yaml(header);
  RunHeader again;
  FUZZ_CHECK(parse_run_header(written, again, error), error);
  FUZZ_CHECK(run_header_yaml(again) == written, "the header does not read back to itself");
  return 0;
}
