// A Matterport connectivity graph (sim_hal/mp3d). Rejected: a one-line error naming the
// file; accepted: one viewpoint per entry with finite coordinates within the building's
// bounds, edges between included viewpoints (i < j), every included viewpoint on a
// floor layer and the others on none.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "sim_hal/mp3d.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::sim;
  const std::string text(reinterpret_cast<const char*>(data), size);
  ScanGraph graph;
  std::string error;
  if (!parse_connectivity_json(text, "fuzz.json", "scan", Mp3dWorldParams{}.layer_gap_m, graph, error)) {
    FUZZ_CHECK(error.rfind("fuzz.json", 0) == 0 && one_line(error), error);
    return 0;
  }
  const int n = static_cast<int>(graph.viewpoints.size());
  FUZZ_CHECK(n > 0 && graph.scan == "scan", "an empty graph accepted");
  for (const ScanViewpoint& v : graph.viewpoints) {
    for (double c : {v.position_m.x_m, v.position_m.y_m, v.camera_z_m, v.floor_z_m})
      FUZZ_CHECK(std::isfinite(c) && std::abs(c) <= kMaxMp3dCoordinateM * 2, "a coordinate out of bounds");
    FUZZ_CHECK(v.included ? v.layer >= 0 && v.layer < graph.layer_count : v.layer == -1, "a viewpoint's layer");
  }
  for (const auto& [i, j] : graph.edges) {
    FUZZ_CHECK(0 <= i && i < j && j < n, "an edge's ends");
    FUZZ_CHECK(graph.viewpoints[static_cast<size_t>(i)].included && graph.viewpoints[static_cast<size_t>(j)].included,
               "an edge to an excluded viewpoint");
  }
  return 0;
}
