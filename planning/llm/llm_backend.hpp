// LLM backends: one blocking interface the planner workers (Brain, Cerebellum) call from
// their own non-RT threads. Backends: openai (an OpenAI-compatible chat-completions
// client on libcurl), replay (answers recorded earlier, exact prompt match), and the
// recording wrapper that writes any backend's exchanges to JSONL. The deterministic
// offline planner does not go through this interface (planning/offline_planner.hpp).
//
// Not real-time code: std::string and allocation are fine here; the loop never calls it.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace ahead::planning {

// An image in a chat message (the Brain's view v_k of an option), sent as a PNG; a
// recording keeps its size and pixel digest instead of its bytes.
struct ChatImage {
  std::string png;  // the PNG file's bytes; empty when read back from a recording
  int width_px = 0;
  int height_px = 0;
  size_t png_bytes = 0;       // size of the PNG as sent
  uint64_t pixel_digest = 0;  // FNV-1a 64 over the BGR pixels (PNG bytes differ between encoders)
};

struct ChatMessage {
  std::string role;  // "system", "user" or "assistant"
  std::string content;
  std::vector<ChatImage> images;  // after the text, in order (the OpenAI vision format)
};

// "fnv1a64:0123456789abcdef", as recordings write a pixel digest.
std::string pixel_digest_text(uint64_t digest);
// Standard base64 (RFC 4648, with padding), for data: URLs.
std::string base64_encode(const std::string& bytes);

struct LlmRequest {
  std::string planner_role;  // "brain" or "cerebellum": selects the model, tags records
  // The replay key with planner_role: parallel Cerebellum workers ask in whatever order
  // their threads run, so replay finds each answer by what it was for, not by position.
  uint64_t context_id = 0;  // DecisionContext::id the request plans for
  int path_index = -1;      // the candidate path (Cerebellum); -1: the Brain, which sees all paths
  std::vector<ChatMessage> messages;
  std::string schema_name;  // name of the structured-output schema (may be empty)
  std::string json_schema;  // JSON Schema text the answer must follow (may be empty)
  double temperature = 0.0;
  int max_tokens = 400;
};

enum class LlmError {
  kNone,
  kTimeout,         // connect or total timeout (after retries)
  kRateLimited,     // 429 after all retries
  kHttpError,       // other non-2xx status after retries (5xx are retried, 4xx not)
  kTransport,       // connection refused, DNS, TLS ...
  kMalformed,       // the HTTP body is not the expected chat-completion JSON
  kRefusal,         // the model refused (message.refusal)
  kTruncated,       // finish_reason "length": the answer was cut off
  kReplayMismatch,  // replay: no record for the request's key, or the prompt differs from it
  kConfig,          // missing API key, bad URL, unknown model role ...
};

const char* llm_error_name(LlmError error);

struct LlmResponse {
  bool ok = false;
  std::string content;  // message.content (the model's answer text) when ok
  LlmError error = LlmError::kNone;
  std::string detail;      // one line, never contains the API key
  int http_status = 0;     // last HTTP status seen (0: none)
  int attempts = 0;        // HTTP attempts made
  double latency_s = 0.0;  // wall time of complete()
};

// The answer inside a 2xx chat-completions body: ok with the content, or kMalformed /
// kRefusal / kTruncated with a one-line detail (an excerpt of the body).
LlmResponse parse_chat_completion(const std::string& body);

class LlmBackend {
 public:
  virtual ~LlmBackend() = default;
  // Blocking; safe to call from several threads at once.
  virtual LlmResponse complete(const LlmRequest& request) = 0;
  // Shutdown: every complete() in progress returns soon with an error, and later ones
  // fail at once. Any thread; idempotent.
  virtual void abort() noexcept {}
  virtual std::string name() const = 0;
};

// Where the JSON schema goes in the request body; servers differ.
enum class SchemaPlacement {
  kResponseFormat,  // OpenAI: "response_format": {"type": "json_schema", "json_schema": {"name", "schema", "strict"}}
  kTopLevel,        // llama.cpp server: "json_schema": {...} at the top level
  kGuidedJson,      // vLLM: "guided_json": {...}
  kJsonObject,      // Ollama / older servers: "response_format": {"type": "json_object"}, schema in the prompt only
  kNone,            // do not send the schema
};

struct OpenAiConfig {
  std::string base_url = "https://api.openai.com/v1";  // ".../chat/completions" is appended
  std::string brain_model = "gpt-4o-2024-05-13";       // the paper's Brain
  std::string cerebellum_model = "gpt-3.5-turbo";      // the paper's Cerebellum
  std::string api_key_env = "OPENAI_API_KEY";          // read at construction; may be unset for local servers
  SchemaPlacement schema_placement = SchemaPlacement::kResponseFormat;
  long connect_timeout_ms = 3000;
  long total_timeout_ms = 20000;    // per attempt
  long request_deadline_ms = 5000;  // one request, all attempts and backoff (an older answer is not executed)
  int max_retries = 3;              // extra attempts after the first (429, 5xx, timeouts, transport)
  long backoff_initial_ms = 500;    // doubled per retry, capped; Retry-After wins when present
  long backoff_max_ms = 8000;
};

// Factories (the implementations live in planning/llm/*.cpp).
std::unique_ptr<LlmBackend> make_openai_backend(const OpenAiConfig& config);
// Replays a JSONL recording, answering each request with the record of its (planner_role,
// context_id, path_index) in file order; null with a one-line error (FILE or FILE:LINE)
// when the file cannot be read or a record is malformed.
std::unique_ptr<LlmBackend> make_replay_backend(const std::string& jsonl_path, std::string& error);
// ... from JSONL lines (a run recording's planner exchanges); source names them in errors
// ("SOURCE:N" for the N-th line).
// match_images false: the requests' images are not compared with the recorded digests (a
// run replay, which has no world to render the Brain's views from).
std::unique_ptr<LlmBackend> make_replay_backend(const std::vector<std::string>& jsonl_lines, const std::string& source,
                                                std::string& error, bool match_images = true);
// Wraps a backend and appends every exchange to a JSONL file (replayable).
std::unique_ptr<LlmBackend> make_recording_backend(std::unique_ptr<LlmBackend> inner, const std::string& jsonl_path,
                                                   std::string& error);
// ... or hands each exchange's JSON line to sink (called from the planner threads, one at a time).
using ExchangeSink = std::function<void(std::string line)>;
std::unique_ptr<LlmBackend> make_recording_backend(std::unique_ptr<LlmBackend> inner, ExchangeSink sink);

}  // namespace ahead::planning
