#include "planning/llm/llm_backend.hpp"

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

}  // namespace ahead::planning
