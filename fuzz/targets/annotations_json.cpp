// The HA-VLN people annotations, human_motion_text.json (sim_hal/mp3d). Rejected: a
// one-line error naming the file, and nothing kept; accepted: a description and a finite
// heading per annotated viewpoint.
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "fuzz/fuzz_check.hpp"
#include "sim_hal/mp3d.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::sim;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::map<std::string, std::vector<AnnotatedHuman>> out;
  std::string error;
  if (!parse_annotations_json(text, "fuzz.json", out, error)) {
    FUZZ_CHECK(error.rfind("fuzz.json", 0) == 0 && one_line(error), error);
    FUZZ_CHECK(out.empty(), "a rejected file left annotations behind");
    return 0;
  }
  for (const auto& [scan, people] : out) {
    for (const AnnotatedHuman& h : people) {
      FUZZ_CHECK(std::isfinite(h.heading_deg), "a heading that is not finite");
      (void)activity_motion(h.description);  // the mapping takes any description
    }
  }
  return 0;
}
