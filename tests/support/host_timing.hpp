// The figures of a run's JSON that measure the host, not the run: compute time on
// CLOCK_MONOTONIC ("stage_worst_us"), the stage runs over budget on it
// ("deadline_misses") and the time the LLM Brain's views took to render and encode
// ("render_ms_mean", "render_ms_max"). Everything else of a lockstep run is the same for a seed.
#pragma once

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

namespace ahead::test {

inline void erase_host_timing(nlohmann::json& j) {
  if (j.is_object()) {
    j.erase("stage_worst_us");
    j.erase("deadline_misses");
    j.erase("render_ms_mean");
    j.erase("render_ms_max");
  }
  if (j.is_structured()) {
    for (nlohmann::json& child : j) erase_host_timing(child);
  }
}

// A JSON file (or JSONL, one document per line) without the host's figures, one document
// per line; an unparsable line comes back as a message (so comparisons fail with it).
inline std::string run_content(const std::string& path) {
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  nlohmann::json whole = nlohmann::json::parse(text, nullptr, false);
  if (!whole.is_discarded()) {
    erase_host_timing(whole);
    return whole.dump() + "\n";
  }
  std::string out;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = std::min(text.find('\n', start), text.size());
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) return "unparsable line in " + path + ": " + line;
    erase_host_timing(j);
    out += j.dump() + "\n";
  }
  return out;
}

}  // namespace ahead::test
