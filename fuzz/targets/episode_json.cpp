// An HA-R2R-DE / R2R episode file (sim_hal/mp3d). Rejected: a one-line error naming the
// file, and the records as they were; accepted: every record with a scan, a path of at
// least two viewpoints and an instruction.
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz/fuzz_check.hpp"
#include "sim_hal/mp3d.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<ahead::sim::EpisodeRecord> out(1);
  out[0].scan = "untouched";
  std::string error;
  if (!ahead::sim::parse_episode_json(text, "fuzz.json", out, error)) {
    FUZZ_CHECK(error.rfind("fuzz.json", 0) == 0 && one_line(error), error);
    FUZZ_CHECK(out.size() == 1 && out[0].scan == "untouched", "a rejected file changed the records");
    return 0;
  }
  for (const ahead::sim::EpisodeRecord& r : out) {
    FUZZ_CHECK(r.path.size() >= 2, "a path of fewer than two viewpoints");
    FUZZ_CHECK(!r.instructions.empty(), "an episode without an instruction");
  }
  return 0;
}
