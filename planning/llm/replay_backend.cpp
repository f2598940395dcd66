// The recording wrapper (one JSON line per exchange) and the replay backend that answers
// from such a file. The planner threads ask in whatever order they run (the parallel
// Cerebellum workers race each other), so replay finds a record by what it was for:
// (planner_role, context_id, path_index); records with the same key (the same context
// asked twice) are taken in file order. Files recorded before the key was written keep
// the old rule, one file-order cursor per planner_role, which holds for a serial run.
#include <chrono>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "planning/llm/llm_backend.hpp"

namespace ahead::planning {
namespace {

using nlohmann::json;

// A message as recorded: its images by size and pixel digest, not their bytes.
json messages_to_json(const std::vector<ChatMessage>& messages) {
  json out = json::array();
  for (const ChatMessage& m : messages) {
    json message = {{"role", m.role}, {"content", m.content}};
    for (const ChatImage& image : m.images) {
      message["images"].push_back({{"width", image.width_px},
                                   {"height", image.height_px},
                                   {"png_bytes", image.png_bytes},
                                   {"digest", pixel_digest_text(image.pixel_digest)}});
    }
    out.push_back(std::move(message));
  }
  return out;
}

// A recorded image: {"width", "height", "png_bytes", "digest": "fnv1a64:<16 hex digits>"}.
bool parse_image(const json& j, ChatImage& image, std::string& why) {
  const auto positive = [&](const char* key, int64_t max, int64_t& out) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number_unsigned() || it->get<uint64_t>() == 0 ||
        it->get<uint64_t>() > static_cast<uint64_t>(max)) {
      why = std::string("an image's ") + key + " is not an integer in 1.." + std::to_string(max);
      return false;
    }
    out = static_cast<int64_t>(it->get<uint64_t>());
    return true;
  };
  if (!j.is_object()) {
    why = "an image is not an object";
    return false;
  }
  int64_t width = 0, height = 0, bytes = 0;
  if (!positive("width", 8192, width) || !positive("height", 8192, height) ||
      !positive("png_bytes", int64_t{1} << 40, bytes)) {
    return false;
  }
  const auto digest = j.find("digest");
  const std::string prefix = "fnv1a64:";
  if (digest == j.end() || !digest->is_string() || digest->get<std::string>().size() != prefix.size() + 16 ||
      digest->get<std::string>().rfind(prefix, 0) != 0 ||
      digest->get<std::string>().find_first_not_of("0123456789abcdef", prefix.size()) != std::string::npos) {
    why = "an image's digest is not \"fnv1a64:<16 hex digits>\"";
    return false;
  }
  image.width_px = static_cast<int>(width);
  image.height_px = static_cast<int>(height);
  image.png_bytes = static_cast<size_t>(bytes);
  image.pixel_digest = std::stoull(digest->get<std::string>().substr(prefix.size()), nullptr, 16);
  return true;
}

// Where two messages' images differ ("" when they do not).
std::string images_differ(const std::vector<ChatImage>& recorded, const std::vector<ChatImage>& asked) {
  if (recorded.size() != asked.size()) {
    return std::to_string(asked.size()) + " images, the recording has " + std::to_string(recorded.size());
  }
  for (size_t i = 0; i < asked.size(); ++i) {
    const ChatImage& r = recorded[i];
    const ChatImage& a = asked[i];
    if (r.width_px != a.width_px || r.height_px != a.height_px || r.pixel_digest != a.pixel_digest) {
      return "image " + std::to_string(i + 1) + " is " + std::to_string(a.width_px) + "x" +
             std::to_string(a.height_px) + " " + pixel_digest_text(a.pixel_digest) + ", the recording's " +
             std::to_string(r.width_px) + "x" + std::to_string(r.height_px) + " " + pixel_digest_text(r.pixel_digest);
    }
  }
  return "";
}

bool error_from_name(const std::string& name, LlmError& error) {
  for (int e = static_cast<int>(LlmError::kNone); e <= static_cast<int>(LlmError::kConfig); ++e) {
    if (name == llm_error_name(static_cast<LlmError>(e))) {
      error = static_cast<LlmError>(e);
      return true;
    }
  }
  return false;
}

class RecordingBackend final : public LlmBackend {
 public:
  RecordingBackend(std::unique_ptr<LlmBackend> inner, ExchangeSink sink)
      : inner_(std::move(inner)), sink_(std::move(sink)) {}
  void abort() noexcept override { inner_->abort(); }

  LlmResponse complete(const LlmRequest& request) override {
    LlmResponse response = inner_->complete(request);
    const json line = {{"planner_role", request.planner_role},
                       {"context_id", request.context_id},
                       {"path_index", request.path_index},
                       {"messages", messages_to_json(request.messages)},
                       {"schema_name", request.schema_name},
                       {"response",
                        {{"ok", response.ok},
                         {"content", response.content},
                         {"error", llm_error_name(response.error)},
                         {"detail", response.detail}}}};
    // Invalid UTF-8 from a server is replaced rather than thrown on.
    const std::string text = line.dump(-1, ' ', false, json::error_handler_t::replace);
    std::lock_guard lock(mutex_);
    sink_(text);
    return response;
  }

  std::string name() const override { return "recording(" + inner_->name() + ")"; }

 private:
  std::unique_ptr<LlmBackend> inner_;
  std::mutex mutex_;  // one writer at a time keeps the lines whole
  ExchangeSink sink_;
};

struct Record {
  int line = 0;
  bool keyed = false;  // has context_id and path_index (else: an older file)
  uint64_t context_id = 0;
  int path_index = -1;
  std::vector<ChatMessage> messages;
  LlmResponse response;
};

// The records of one key (or of one role, keyless), and the next one to replay.
struct Queue {
  std::vector<Record> records;  // in file order
  size_t next = 0;
};

using Key = std::tuple<std::string, uint64_t, int>;  // planner_role, context_id, path_index

// "cerebellum context 12 path 3"; the Brain's requests (path -1) have no path.
std::string describe(const std::string& role, uint64_t context_id, int path_index) {
  std::string text = role + " context " + std::to_string(context_id);
  if (path_index >= 0) text += " path " + std::to_string(path_index);
  return text;
}

// The optional key of a record: both fields or neither; false with a reason when bad.
bool parse_key(const json& doc, Record& record, std::string& why) {
  const auto context = doc.find("context_id");
  const auto path = doc.find("path_index");
  if (context == doc.end() && path == doc.end()) return true;
  if (context == doc.end() || path == doc.end()) {
    why = context == doc.end() ? "path_index without context_id" : "context_id without path_index";
    return false;
  }
  if (!context->is_number_unsigned()) {
    why = "context_id is not a non-negative integer: " + context->dump();
    return false;
  }
  if (!path->is_number_integer() || path->get<int64_t>() < -1 || path->get<int64_t>() > 255) {
    why = "path_index is not an integer in -1..255: " + path->dump();
    return false;
  }
  record.keyed = true;
  record.context_id = context->get<uint64_t>();
  record.path_index = static_cast<int>(path->get<int64_t>());
  return true;
}

// One record from a parsed JSONL line; false with a reason when a field is missing.
bool parse_record(const json& doc, std::string& role, Record& record, std::string& why) {
  const auto string_at = [](const json& object, const char* key, std::string& out) {
    const auto it = object.find(key);
    if (it == object.end() || !it->is_string()) return false;
    out = it->get<std::string>();
    return true;
  };
  if (!doc.is_object() || !string_at(doc, "planner_role", role)) {
    why = "no planner_role";
    return false;
  }
  if (!parse_key(doc, record, why)) return false;
  const auto messages = doc.find("messages");
  if (messages == doc.end() || !messages->is_array()) {
    why = "no messages array";
    return false;
  }
  for (const json& m : *messages) {
    ChatMessage message;
    if (!m.is_object() || !string_at(m, "role", message.role) || !string_at(m, "content", message.content)) {
      why = "a message without role and content";
      return false;
    }
    if (const auto images = m.find("images"); images != m.end()) {
      if (!images->is_array()) {
        why = "a message's images are not an array";
        return false;
      }
      for (const json& j : *images) {
        ChatImage image;
        if (!parse_image(j, image, why)) return false;
        message.images.push_back(image);
      }
    }
    record.messages.push_back(std::move(message));
  }
  const auto response = doc.find("response");
  std::string error_name;
  if (response == doc.end() || !response->is_object() || !response->contains("ok") ||
      !response->at("ok").is_boolean() || !string_at(*response, "content", record.response.content) ||
      !string_at(*response, "error", error_name) || !string_at(*response, "detail", record.response.detail)) {
    why = "no response {ok, content, error, detail}";
    return false;
  }
  if (!error_from_name(error_name, record.response.error)) {
    why = "unknown error " + json(error_name).dump();  // escaped: the reason is one line
    return false;
  }
  record.response.ok = response->at("ok").get<bool>();
  if (record.response.ok != (record.response.error == LlmError::kNone)) {
    why = "response ok is " + std::string(record.response.ok ? "true" : "false") + " but its error is " + error_name;
    return false;
  }
  return true;
}

class ReplayBackend final : public LlmBackend {
 public:
  ReplayBackend(std::string path, std::map<Key, Queue> keyed, std::map<std::string, Queue> keyless, bool match_images)
      : path_(std::move(path)), keyed_(std::move(keyed)), keyless_(std::move(keyless)), match_images_(match_images) {}

  LlmResponse complete(const LlmRequest& request) override {
    const auto started = std::chrono::steady_clock::now();
    LlmResponse r = lookup(request);
    r.latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return r;
  }

  std::string name() const override { return "replay"; }

 private:
  // A mismatch leaves the queue where it is: the run has diverged from the recording.
  LlmResponse lookup(const LlmRequest& request) {
    std::lock_guard lock(mutex_);
    const std::string key = describe(request.planner_role, request.context_id, request.path_index);
    const auto keyed = keyed_.find(Key{request.planner_role, request.context_id, request.path_index});
    if (keyed != keyed_.end()) {
      Queue& queue = keyed->second;
      if (queue.next >= queue.records.size()) {
        return mismatch(path_ + ": no more recorded exchanges for role " + key + " (all " +
                        std::to_string(queue.records.size()) + " replayed)");
      }
      return take(queue, request, key);
    }
    // Keyless records (a file from before the key was recorded): the role's file order.
    const auto role = keyless_.find(request.planner_role);
    if (role == keyless_.end()) return mismatch(path_ + ": no recorded exchange for " + key);
    if (role->second.next >= role->second.records.size()) {
      return mismatch("no more recorded exchanges for role " + request.planner_role + " in " + path_);
    }
    return take(role->second, request, "role " + request.planner_role);
  }

  // The queue's next record if its messages are the request's (then it is consumed).
  LlmResponse take(Queue& queue, const LlmRequest& request, const std::string& key) {
    const Record& record = queue.records[queue.next];
    const size_t common = std::min(record.messages.size(), request.messages.size());
    size_t differs = 0;
    while (differs < common && record.messages[differs].role == request.messages[differs].role &&
           record.messages[differs].content == request.messages[differs].content) {
      ++differs;
    }
    const std::string where = path_ + ":" + std::to_string(record.line) + ": replay mismatch for " + key + ": message ";
    if (differs < common || record.messages.size() != request.messages.size()) {
      return mismatch(where + std::to_string(differs) + " differs from the recording");
    }
    for (size_t m = 0; match_images_ && m < common; ++m) {
      const std::string why = images_differ(record.messages[m].images, request.messages[m].images);
      if (!why.empty()) return mismatch(where + std::to_string(m) + "'s images differ from the recording: " + why);
    }
    ++queue.next;
    return record.response;
  }

  static LlmResponse mismatch(std::string detail) {
    LlmResponse r;
    r.error = LlmError::kReplayMismatch;
    r.detail = std::move(detail);
    return r;
  }

  const std::string path_;
  std::mutex mutex_;  // guards the queues' cursors (the planner threads ask at once)
  std::map<Key, Queue> keyed_;
  std::map<std::string, Queue> keyless_;  // per planner_role
  const bool match_images_;
};

}  // namespace

std::unique_ptr<LlmBackend> make_recording_backend(std::unique_ptr<LlmBackend> inner, const std::string& jsonl_path,
                                                   std::string& error) {
  if (!inner) {
    error = "recording backend needs an inner backend";
    return nullptr;
  }
  auto file = std::make_shared<std::ofstream>(jsonl_path, std::ios::app);
  if (!*file) {
    error = "cannot open " + jsonl_path + " for appending";
    return nullptr;
  }
  return make_recording_backend(std::move(inner), [file](const std::string& line) {
    *file << line << '\n' << std::flush;
  });
}

std::unique_ptr<LlmBackend> make_recording_backend(std::unique_ptr<LlmBackend> inner, ExchangeSink sink) {
  if (!inner) return nullptr;
  return std::make_unique<RecordingBackend>(std::move(inner), std::move(sink));
}

std::unique_ptr<LlmBackend> make_replay_backend(const std::vector<std::string>& jsonl_lines, const std::string& source,
                                                std::string& error, bool match_images) {
  std::map<Key, Queue> keyed;
  std::map<std::string, Queue> keyless;
  int line = 0;
  for (const std::string& text : jsonl_lines) {
    ++line;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const json doc = json::parse(text, nullptr, false);
    std::string role;
    Record record;
    std::string why = "not valid JSON";
    if (doc.is_discarded() || !parse_record(doc, role, record, why)) {
      error = source + ":" + std::to_string(line) + ": malformed record: " + why;
      return nullptr;
    }
    record.line = line;
    Queue& queue = record.keyed ? keyed[Key{role, record.context_id, record.path_index}] : keyless[role];
    queue.records.push_back(std::move(record));
  }
  return std::make_unique<ReplayBackend>(source, std::move(keyed), std::move(keyless), match_images);
}

std::unique_ptr<LlmBackend> make_replay_backend(const std::string& jsonl_path, std::string& error) {
  std::ifstream file(jsonl_path);
  if (!file) {
    error = "cannot open " + jsonl_path;
    return nullptr;
  }
  std::vector<std::string> lines;
  for (std::string text; std::getline(file, text);) lines.push_back(std::move(text));
  return make_replay_backend(lines, jsonl_path, error);
}

}  // namespace ahead::planning
