// The learned PRA's weights file (planning/learned_pra_weights.hpp) and the network built
// from it. Refused: a one-line error naming the source and nothing kept. Accepted: the
// tensors are what the bytes say (serialising them again gives the same bytes, every
// value finite), and a network built from them either loads with every tensor of its
// shape or is refused; one that loads gives finite heads, U and u in [0, 1], whatever
// its weights (a non-finite output becomes the most cautious heads, counted).
#include <cmath>
#include <memory>
#include <string>

#include "fuzz/fuzz_check.hpp"
#include "planning/learned_pra.hpp"
#include "planning/learned_pra_weights.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::planning;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  PraWeightsFile file;
  std::string error;
  if (!parse_pra_weights(bytes, "fuzz.bin", file, error)) {
    FUZZ_CHECK(!error.empty() && one_line(error) && error.find("fuzz.bin") != std::string::npos, error);
    FUZZ_CHECK(file.tensors.empty() && file.meta.empty(), "a refused file left a partial result");
    return 0;
  }
  FUZZ_CHECK(serialize_pra_weights(file) == bytes, "the tensors are not what the bytes say");
  for (const NamedTensor& t : file.tensors) {
    size_t count = 1;
    for (uint32_t d : t.dims) count *= d;
    FUZZ_CHECK(!t.dims.empty() && count == t.values.size(), t.name);
    for (float v : t.values) FUZZ_CHECK(std::isfinite(v), t.name);
  }
  std::unique_ptr<LearnedPra> pra = LearnedPra::from_weights(file, "fuzz.bin", {}, error);
  if (!pra) {
    FUZZ_CHECK(!error.empty() && one_line(error) && error.find("fuzz.bin") != std::string::npos, error);
    return 0;
  }
  // A network that loaded: a path through a forecast with someone on it.
  auto sogm = std::make_unique<ahead::perception::Sogm>();
  for (size_t j = 0; j < ahead::kSogmSteps; ++j) sogm->dynamic[j][48 * 96 + 50 + j] = 0.8f;
  sogm->static_occupancy[40 * 96 + 40] = 1.0f;
  ahead::perception::PathSet paths;
  ahead::perception::CandidatePath path;
  for (size_t l = 0; l < ahead::kKeypoints; ++l) {
    const double s = 0.4 * static_cast<double>(l + 1);
    path.keypoints[l] = {{s, 0.0}, s / 0.5, s};
  }
  paths.paths.push_back(path);
  std::array<PraHeads, ahead::kMaxPaths> heads;
  FUZZ_CHECK(pra->associate(*sogm, paths, heads) == 1, "one path in, one out");
  const PraHeads& h = heads[0];
  for (float z : h.z_lvl) FUZZ_CHECK(std::isfinite(z), "z_lvl");
  for (float z : h.z_obs) FUZZ_CHECK(std::isfinite(z), "z_obs");
  for (size_t l = 0; l < ahead::kKeypoints; ++l) {
    FUZZ_CHECK(h.u[l] >= 0.0f && h.u[l] <= 1.0f, "u");
    for (float v : h.U[l]) FUZZ_CHECK(v >= 0.0f && v <= 1.0f, "U");
  }
  return 0;
}
