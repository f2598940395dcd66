// OpenAI-compatible chat-completions client. One I/O thread drives a curl_multi handle;
// complete() hands its transfer to that thread and blocks on a future. Retries are
// scheduled (a due time per transfer), never slept, so one request's backoff does not
// hold up the others. Retries are logged at debug level (the API key redacted).
#include <curl/curl.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <future>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "planning/llm/llm_backend.hpp"

namespace ahead::planning {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// What one finished HTTP attempt amounts to, and whether another attempt may help.
struct AttemptOutcome {
  LlmResponse response;
  bool retryable = false;
};

struct Transfer {
  CURL* easy = nullptr;
  std::string body;  // the request body; curl reads it in place
  std::string response_body;
  std::optional<double> retry_after_s;  // from the latest response's headers
  char curl_error[CURL_ERROR_SIZE] = {};
  int attempts = 0;
  int http_status = 0;         // the last status any attempt got
  Clock::time_point due;       // when a scheduled retry starts
  Clock::time_point deadline;  // the request's, across all attempts
  std::promise<LlmResponse> done;
};

struct EasyDeleter {
  void operator()(CURL* easy) const { curl_easy_cleanup(easy); }
};

LlmResponse failure(LlmError error, std::string detail) {
  LlmResponse r;
  r.error = error;
  r.detail = std::move(detail);
  return r;
}

// A body excerpt fit for a one-line detail.
std::string one_line(const std::string& text, size_t max_chars = 200) {
  std::string out = text.substr(0, max_chars);
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20) c = ' ';
  }
  if (text.size() > max_chars) out += "...";
  return out;
}

size_t on_body(char* data, size_t size, size_t count, void* user) {
  static_cast<Transfer*>(user)->response_body.append(data, size * count);
  return size * count;
}

// Picks up Retry-After (delay-seconds, integer or decimal; the HTTP-date form is ignored
// and the backoff used instead).
size_t on_header(char* data, size_t size, size_t count, void* user) {
  auto& transfer = *static_cast<Transfer*>(user);
  const std::string line(data, size * count);
  if (line.rfind("HTTP/", 0) == 0) transfer.retry_after_s.reset();  // a new response (e.g. after 100)
  const std::string name = "retry-after:";
  if (line.size() > name.size() && std::equal(name.begin(), name.end(), line.begin(), [](char a, char b) {
        return a == std::tolower(static_cast<unsigned char>(b));
      })) {
    const char* value = line.c_str() + name.size();
    char* end = nullptr;
    const double seconds = std::strtod(value, &end);
    while (std::isspace(static_cast<unsigned char>(*end))) ++end;
    if (end != value && *end == '\0' && seconds >= 0.0) transfer.retry_after_s = seconds;
  }
  return size * count;
}

}  // namespace

LlmResponse parse_chat_completion(const std::string& body) {
  const json doc = json::parse(body, nullptr, false);
  if (doc.is_discarded()) return failure(LlmError::kMalformed, "response body is not JSON: " + one_line(body));
  const auto choices = doc.find("choices");
  if (!doc.is_object() || choices == doc.end() || !choices->is_array() || choices->empty() ||
      !(*choices)[0].is_object()) {
    return failure(LlmError::kMalformed, "response has no choices: " + one_line(body));
  }
  const json& choice = (*choices)[0];
  const auto message = choice.find("message");
  if (message == choice.end() || !message->is_object()) {
    return failure(LlmError::kMalformed, "choices[0] has no message: " + one_line(body));
  }
  if (const auto refusal = message->find("refusal"); refusal != message->end() && refusal->is_string()) {
    return failure(LlmError::kRefusal, "model refused: " + one_line(refusal->get<std::string>()));
  }
  const auto content = message->find("content");
  if (content == message->end() || !content->is_string()) {
    return failure(LlmError::kMalformed, "choices[0].message.content is not a string: " + one_line(body));
  }
  LlmResponse r;
  r.content = content->get<std::string>();
  const auto finish = choice.find("finish_reason");
  if (finish != choice.end() && finish->is_string() && finish->get<std::string>() == "length") {
    r.error = LlmError::kTruncated;
    r.detail = "answer cut off at max_tokens (finish_reason \"length\")";
    return r;
  }
  r.ok = true;
  return r;
}

namespace {

AttemptOutcome classify(CURLcode code, int status, const Transfer& transfer) {
  AttemptOutcome out;
  if (code == CURLE_OPERATION_TIMEDOUT) {
    out.response = failure(LlmError::kTimeout, std::string("timeout: ") + transfer.curl_error);
    out.retryable = true;
  } else if (code == CURLE_URL_MALFORMAT || code == CURLE_UNSUPPORTED_PROTOCOL) {
    out.response = failure(LlmError::kConfig, std::string("bad base_url: ") + transfer.curl_error);
  } else if (code != CURLE_OK) {
    const char* why = transfer.curl_error[0] != '\0' ? transfer.curl_error : curl_easy_strerror(code);
    out.response = failure(LlmError::kTransport, std::string("transport: ") + why);
    out.retryable = true;
  } else if (status >= 200 && status < 300) {
    out.response = parse_chat_completion(transfer.response_body);
  } else {
    const bool rate_limited = status == 429;
    out.response = failure(rate_limited ? LlmError::kRateLimited : LlmError::kHttpError,
                           "HTTP " + std::to_string(status) + ": " + one_line(transfer.response_body));
    out.retryable = rate_limited || status >= 500;
  }
  return out;
}

void init_curl_once() {
  static const CURLcode code = curl_global_init(CURL_GLOBAL_DEFAULT);
  (void)code;  // a failure shows up as curl_multi_init() returning null
}

class OpenAiBackend final : public LlmBackend {
 public:
  explicit OpenAiBackend(const OpenAiConfig& config) : config_(config) {
    init_curl_once();
    std::string base = config_.base_url;
    while (!base.empty() && base.back() == '/') base.pop_back();
    url_ = base + "/chat/completions";
    if (const char* key = std::getenv(config_.api_key_env.c_str()); key != nullptr) api_key_ = key;
    headers_ = curl_slist_append(headers_, "Content-Type: application/json");
    headers_ = curl_slist_append(headers_, "Expect:");  // no 100-continue round trip
    if (!api_key_.empty()) headers_ = curl_slist_append(headers_, ("Authorization: Bearer " + api_key_).c_str());
    multi_ = curl_multi_init();
    if (multi_ != nullptr) io_thread_ = std::thread([this] { run(); });
  }

  ~OpenAiBackend() override {
    abort();
    if (io_thread_.joinable()) io_thread_.join();
    if (multi_ != nullptr) curl_multi_cleanup(multi_);
    curl_slist_free_all(headers_);
  }

  LlmResponse complete(const LlmRequest& request) override {
    const auto started = Clock::now();
    LlmResponse r = perform(request);
    // Only locals from here on: the backend may be being destroyed (which is what woke us).
    r.latency_s = std::chrono::duration<double>(Clock::now() - started).count();
    return r;
  }

  std::string name() const override { return "openai"; }

  void abort() noexcept override {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    if (multi_ != nullptr) curl_multi_wakeup(multi_);
  }

 private:
  LlmResponse perform(const LlmRequest& request) {
    Transfer transfer;
    std::string error;
    if (!build_body(request, transfer.body, error)) return failure(LlmError::kConfig, error);
    const std::unique_ptr<CURL, EasyDeleter> easy(curl_easy_init());
    if (multi_ == nullptr || !easy) return failure(LlmError::kConfig, "libcurl could not be initialised");
    transfer.easy = easy.get();
    curl_easy_setopt(easy.get(), CURLOPT_URL, url_.c_str());
    curl_easy_setopt(easy.get(), CURLOPT_POST, 1L);
    curl_easy_setopt(easy.get(), CURLOPT_POSTFIELDS, transfer.body.data());
    curl_easy_setopt(easy.get(), CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(transfer.body.size()));
    curl_easy_setopt(easy.get(), CURLOPT_HTTPHEADER, headers_);
    curl_easy_setopt(easy.get(), CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(easy.get(), CURLOPT_WRITEDATA, &transfer);
    curl_easy_setopt(easy.get(), CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(easy.get(), CURLOPT_HEADERDATA, &transfer);
    curl_easy_setopt(easy.get(), CURLOPT_ERRORBUFFER, transfer.curl_error);
    curl_easy_setopt(easy.get(), CURLOPT_CONNECTTIMEOUT_MS, config_.connect_timeout_ms);
    curl_easy_setopt(easy.get(), CURLOPT_TIMEOUT_MS, config_.total_timeout_ms);
    curl_easy_setopt(easy.get(), CURLOPT_NOSIGNAL, 1L);  // timeouts without SIGALRM: we are multi-threaded
    curl_easy_setopt(easy.get(), CURLOPT_PRIVATE, &transfer);
    transfer.deadline = Clock::now() + std::chrono::milliseconds(config_.request_deadline_ms);
    std::future<LlmResponse> done = transfer.done.get_future();
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return failure(LlmError::kTransport, "aborted: backend is shutting down");
      incoming_.push_back(&transfer);
      curl_multi_wakeup(multi_);
    }
    return done.get();  // the I/O thread is done with the handle once it sets this
  }

  // Text only: "content" is the text. With images, the vision format: a text part, then
  // one image_url part per image with its PNG as a data: URL.
  static json message_json(const ChatMessage& m) {
    if (m.images.empty()) return {{"role", m.role}, {"content", m.content}};
    json parts = json::array({{{"type", "text"}, {"text", m.content}}});
    for (const ChatImage& image : m.images) {
      parts.push_back(
          {{"type", "image_url"}, {"image_url", {{"url", "data:image/png;base64," + base64_encode(image.png)}}}});
    }
    return {{"role", m.role}, {"content", std::move(parts)}};
  }

  bool build_body(const LlmRequest& request, std::string& body, std::string& error) const {
    const std::string* model = request.planner_role == "brain"        ? &config_.brain_model
                               : request.planner_role == "cerebellum" ? &config_.cerebellum_model
                                                                      : nullptr;
    if (model == nullptr) {
      error = "unknown planner_role \"" + request.planner_role + "\" (expected brain or cerebellum)";
      return false;
    }
    json doc = {{"model", *model},
                {"temperature", request.temperature},
                {"max_tokens", request.max_tokens},
                {"messages", json::array()}};
    for (const ChatMessage& m : request.messages) doc["messages"].push_back(message_json(m));
    if (!request.json_schema.empty()) {
      json schema = json::parse(request.json_schema, nullptr, false);
      if (schema.is_discarded()) {
        error = "json_schema of \"" + request.schema_name + "\" is not valid JSON";
        return false;
      }
      switch (config_.schema_placement) {
        case SchemaPlacement::kResponseFormat:
          doc["response_format"] = {{"type", "json_schema"},
                                    {"json_schema",
                                     {{"name", request.schema_name.empty() ? "answer" : request.schema_name},
                                      {"schema", std::move(schema)},
                                      {"strict", true}}}};
          break;
        case SchemaPlacement::kTopLevel: doc["json_schema"] = std::move(schema); break;
        case SchemaPlacement::kGuidedJson: doc["guided_json"] = std::move(schema); break;
        case SchemaPlacement::kJsonObject: doc["response_format"] = {{"type", "json_object"}}; break;
        case SchemaPlacement::kNone: break;
      }
    }
    body = doc.dump(-1, ' ', false, json::error_handler_t::replace);  // bad UTF-8 in a prompt must not throw
    return true;
  }

  // The I/O thread ---------------------------------------------------------------
  // Behind an exception barrier: whatever escapes fails every transfer (the callers get an
  // error, never a hang) and the backend refuses new requests.
  void run() {
    try {
      loop();
    } catch (const std::exception& e) {
      log_failure(e.what());
    } catch (...) {
      log_failure("unknown exception");
    }
    abort();
    fail_all_on_shutdown();
  }

  static void log_failure(const char* what) noexcept {
    try {
      spdlog::error("openai: the I/O thread failed: {}", what);
    } catch (...) {  // the failure is reported to every caller anyway
    }
  }

  void loop() {
    for (;;) {
      std::vector<Transfer*> fresh;
      {
        std::lock_guard lock(mutex_);
        if (stopping_) break;
        // Owned from here on (failed at shutdown unless finished); if the insert throws,
        // they are still in incoming_.
        owned_.insert(owned_.end(), incoming_.begin(), incoming_.end());
        fresh.swap(incoming_);
      }
      for (Transfer* t : fresh) start_attempt(*t);
      start_due_retries();
      int running = 0;
      curl_multi_perform(multi_, &running);
      int queued = 0;
      while (CURLMsg* msg = curl_multi_info_read(multi_, &queued)) {
        if (msg->msg == CURLMSG_DONE) finish_attempt(msg->easy_handle, msg->data.result);
      }
      // curl_multi_poll also returns at curl's own next timeout and on curl_multi_wakeup.
      curl_multi_poll(multi_, nullptr, 0, poll_timeout_ms(), nullptr);
    }
  }

  void start_attempt(Transfer& t) {
    t.response_body.clear();
    t.retry_after_s.reset();
    t.curl_error[0] = '\0';
    ++t.attempts;
    // This attempt may take what is left of the request's deadline, at most its own timeout.
    const long left_ms =
        static_cast<long>(std::chrono::ceil<std::chrono::milliseconds>(t.deadline - Clock::now()).count());
    curl_easy_setopt(t.easy, CURLOPT_TIMEOUT_MS, std::max(1L, std::min(config_.total_timeout_ms, left_ms)));
    if (curl_multi_add_handle(multi_, t.easy) != CURLM_OK) {
      finish(t, failure(LlmError::kTransport, "curl_multi_add_handle failed"));
      return;
    }
    active_.push_back(&t);
  }

  void start_due_retries() {
    const auto now = Clock::now();
    std::vector<Transfer*> due;
    std::erase_if(waiting_, [&](Transfer* t) {
      if (t->due > now) return false;
      due.push_back(t);
      return true;
    });
    for (Transfer* t : due) start_attempt(*t);
  }

  int poll_timeout_ms() const {
    long ms = 1000;  // nothing scheduled: sleep until curl or a new request wakes us
    const auto now = Clock::now();
    for (const Transfer* t : waiting_) {
      const auto left = std::chrono::ceil<std::chrono::milliseconds>(t->due - now).count();
      ms = std::min(ms, std::max(0L, static_cast<long>(left)));
    }
    return static_cast<int>(ms);
  }

  void finish_attempt(CURL* easy, CURLcode code) {
    Transfer* t = nullptr;
    curl_easy_getinfo(easy, CURLINFO_PRIVATE, reinterpret_cast<char**>(&t));
    long status = 0;
    curl_easy_getinfo(easy, CURLINFO_RESPONSE_CODE, &status);
    curl_multi_remove_handle(multi_, easy);
    std::erase(active_, t);
    if (status != 0) t->http_status = static_cast<int>(status);
    AttemptOutcome outcome = classify(code, static_cast<int>(status), *t);
    const std::chrono::milliseconds delay = retry_delay(*t);
    const bool in_time = Clock::now() + delay < t->deadline;
    if (outcome.retryable && t->attempts <= config_.max_retries && in_time) {
      spdlog::debug("openai: attempt {} failed ({}), retrying in {} ms", t->attempts, redact(outcome.response.detail),
                    delay.count());
      t->due = Clock::now() + delay;
      waiting_.push_back(t);
      return;
    }
    if (outcome.retryable && !in_time) {
      outcome.response.detail = "request deadline (" + std::to_string(config_.request_deadline_ms) +
                                " ms) reached: " + outcome.response.detail;
    }
    if (!outcome.response.ok && t->attempts > 1) {
      outcome.response.detail = "after " + std::to_string(t->attempts) + " attempts: " + outcome.response.detail;
    }
    finish(*t, std::move(outcome.response));
  }

  // Retry-After when the server sent one, else backoff_initial_ms doubled per retry;
  // both capped at backoff_max_ms.
  std::chrono::milliseconds retry_delay(const Transfer& t) const {
    const double cap_ms = static_cast<double>(config_.backoff_max_ms);
    double ms = static_cast<double>(config_.backoff_initial_ms);
    if (t.retry_after_s) {
      ms = *t.retry_after_s * 1000.0;
    } else {
      for (int retry = 1; retry < t.attempts && ms < cap_ms; ++retry) ms *= 2.0;
    }
    return std::chrono::milliseconds(static_cast<long>(std::clamp(ms, 0.0, cap_ms)));
  }

  void finish(Transfer& t, LlmResponse response) {
    std::erase(owned_, &t);
    response.attempts = t.attempts;
    response.http_status = t.http_status;
    response.detail = redact(std::move(response.detail));
    t.done.set_value(std::move(response));  // the caller may free t from here on
  }

  // Every transfer not finished yet ends with an error (in flight, waiting for a retry,
  // between lists when an exception escaped, or not yet picked up); new ones are refused
  // (stopping_). Never throws: a caller must not wait forever.
  void fail_all_on_shutdown() noexcept {
    for (Transfer* t : active_) curl_multi_remove_handle(multi_, t->easy);
    active_.clear();
    waiting_.clear();
    std::vector<Transfer*> owned, incoming;  // swaps: nothing allocates here
    owned.swap(owned_);
    {
      std::lock_guard lock(mutex_);
      incoming.swap(incoming_);
    }
    for (Transfer* t : owned) fail(*t);
    for (Transfer* t : incoming) fail(*t);
  }

  void fail(Transfer& t) noexcept {
    try {
      finish(t, failure(LlmError::kTransport, "aborted: backend shut down with the request in flight"));
    } catch (...) {
      try {
        LlmResponse bare;
        bare.error = LlmError::kTransport;
        t.done.set_value(std::move(bare));
      } catch (...) {  // already set: nothing is waiting on it
      }
    }
  }

  // The key is only ever put into the Authorization header, but an error body may echo it.
  std::string redact(std::string text) const {
    if (api_key_.empty()) return text;
    const std::string mask = "<redacted>";
    for (size_t at = text.find(api_key_); at != std::string::npos; at = text.find(api_key_, at + mask.size())) {
      text.replace(at, api_key_.size(), mask);
    }
    return text;
  }

  const OpenAiConfig config_;
  std::string url_;
  std::string api_key_;
  curl_slist* headers_ = nullptr;  // shared by all transfers, read-only after construction
  CURLM* multi_ = nullptr;

  std::mutex mutex_;  // guards incoming_ and stopping_
  std::vector<Transfer*> incoming_;
  bool stopping_ = false;

  // Owned by the I/O thread.
  std::vector<Transfer*> active_;   // in the multi handle
  std::vector<Transfer*> waiting_;  // retry scheduled at Transfer::due
  std::vector<Transfer*> owned_;    // every transfer taken from incoming_ and not finished
  std::thread io_thread_;
};

}  // namespace

std::unique_ptr<LlmBackend> make_openai_backend(const OpenAiConfig& config) {
  return std::make_unique<OpenAiBackend>(config);
}

}  // namespace ahead::planning
