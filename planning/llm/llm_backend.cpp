#include "planning/llm/llm_backend.hpp"

#include <algorithm>
#include <cstdio>

namespace ahead::planning {

const char* llm_error_name(LlmError error) {
  switch (error) {
    case LlmError::kNone: return "none";
    case LlmError::kTimeout: return "timeout";
    case LlmError::kRateLimited: return "rate_limited";
    case LlmError::kHttpError: return "http_error";
    case LlmError::kTransport: return "transport";
    case LlmError::kMalformed: return "malformed";
    case LlmError::kRefusal: return "refusal";
    case LlmError::kTruncated: return "truncated";
    case LlmError::kReplayMismatch: return "replay_mismatch";
    case LlmError::kConfig: return "config";
  }
  return "unknown";
}

std::string pixel_digest_text(uint64_t digest) {
  char text[32];
  std::snprintf(text, sizeof text, "fnv1a64:%016llx", static_cast<unsigned long long>(digest));
  return text;
}

std::string base64_encode(const std::string& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    uint32_t group = 0;
    for (size_t k = 0; k < 3; ++k) {
      group = (group << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    }
    for (size_t k = 0; k < 4; ++k) out += k <= n ? kAlphabet[(group >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

}  // namespace ahead::planning
