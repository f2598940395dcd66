#include "sim_hal/faults.hpp"

#include <cmath>
#include <cstdlib>

namespace ahead::sim {

bool parse_fault_injection(const std::string& text, FaultInjection& out, std::string& error) {
  const size_t at = text.find('@');
  std::string kinds;
  for (const char* name : kFaultKindNames) kinds += std::string(kinds.empty() ? "" : ", ") + name;
  if (at == std::string::npos) {
    error = "fault '" + text + "': expected KIND@SECONDS (kinds: " + kinds + ")";
    return false;
  }
  const std::string kind = text.substr(0, at), when = text.substr(at + 1);
  bool known = false;
  for (size_t k = 0; k < kFaultKindNames.size(); ++k) {
    if (kind == kFaultKindNames[k]) {
      out.kind = static_cast<FaultKind>(k);
      known = true;
    }
  }
  if (!known) {
    error = "fault '" + text + "': unknown kind '" + kind + "' (kinds: " + kinds + ")";
    return false;
  }
  char* end = nullptr;
  const double seconds = std::strtod(when.c_str(), &end);
  if (when.empty() || end != when.c_str() + when.size() || !std::isfinite(seconds) || seconds < 0.0 || seconds > 1e6) {
    error = "fault '" + text + "': '" + when + "' is not a time in seconds >= 0";
    return false;
  }
  out.at_ns = std::llround(seconds * 1e9);
  return true;
}

}  // namespace ahead::sim
