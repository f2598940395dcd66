// The recording wrapper (one JSON line per exchange) and the replay backend that answers
// from such a file. Replay keeps one cursor per planner_role: the workers run on their own
// threads, so calls of different roles interleave differently from run to run, but each
// role's own sequence of prompts is fixed by the episode.
#include <chrono>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "planning/llm/llm_backend.hpp"

namespace ahead::planning {
namespace {

using nlohmann::json;

json messages_to_json(const std::vector<ChatMessage>& messages) {
  json out = json::array();
  for (const ChatMessage& m : messages) out.push_back({{"role", m.role}, {"content", m.content}});
  return out;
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
  RecordingBackend(std::unique_ptr<LlmBackend> inner, std::ofstream file)
      : inner_(std::move(inner)), file_(std::move(file)) {}
  void abort() noexcept override { inner_->abort(); }

  LlmResponse complete(const LlmRequest& request) override {
    LlmResponse response = inner_->complete(request);
    const json line = {{"planner_role", request.planner_role},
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
    file_ << text << '\n' << std::flush;
    return response;
  }

  std::string name() const override { return "recording(" + inner_->name() + ")"; }

 private:
  std::unique_ptr<LlmBackend> inner_;
  std::mutex mutex_;  // one writer at a time keeps the lines whole
  std::ofstream file_;
};

struct Record {
  int line = 0;
  std::vector<ChatMessage> messages;
  LlmResponse response;
};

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
    why = "unknown error \"" + error_name + "\"";
    return false;
  }
  record.response.ok = response->at("ok").get<bool>();
  return true;
}

class ReplayBackend final : public LlmBackend {
 public:
  ReplayBackend(std::string path, std::map<std::string, std::vector<Record>> records)
      : path_(std::move(path)), records_(std::move(records)) {}

  LlmResponse complete(const LlmRequest& request) override {
    const auto started = std::chrono::steady_clock::now();
    LlmResponse r = lookup(request);
    r.latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return r;
  }

  std::string name() const override { return "replay"; }

 private:
  // A mismatch leaves the cursor where it is: the run has diverged from the recording.
  LlmResponse lookup(const LlmRequest& request) {
    std::lock_guard lock(mutex_);
    const auto role = records_.find(request.planner_role);
    size_t& cursor = cursors_[request.planner_role];
    if (role == records_.end() || cursor >= role->second.size()) {
      return mismatch("no more recorded exchanges for role " + request.planner_role + " in " + path_);
    }
    const Record& record = role->second[cursor];
    const size_t common = std::min(record.messages.size(), request.messages.size());
    size_t differs = 0;
    while (differs < common && record.messages[differs].role == request.messages[differs].role &&
           record.messages[differs].content == request.messages[differs].content) {
      ++differs;
    }
    if (differs < common || record.messages.size() != request.messages.size()) {
      return mismatch(path_ + ":" + std::to_string(record.line) + ": replay mismatch for role " + request.planner_role +
                      ": message " + std::to_string(differs) + " differs from the recording");
    }
    ++cursor;
    return record.response;
  }

  static LlmResponse mismatch(std::string detail) {
    LlmResponse r;
    r.error = LlmError::kReplayMismatch;
    r.detail = std::move(detail);
    return r;
  }

  const std::string path_;
  const std::map<std::string, std::vector<Record>> records_;  // per planner_role, in file order
  std::mutex mutex_;                                          // guards cursors_
  std::map<std::string, size_t> cursors_;
};

}  // namespace

std::unique_ptr<LlmBackend> make_recording_backend(std::unique_ptr<LlmBackend> inner, const std::string& jsonl_path,
                                                   std::string& error) {
  if (!inner) {
    error = "recording backend needs an inner backend";
    return nullptr;
  }
  std::ofstream file(jsonl_path, std::ios::app);
  if (!file) {
    error = "cannot open " + jsonl_path + " for appending";
    return nullptr;
  }
  return std::make_unique<RecordingBackend>(std::move(inner), std::move(file));
}

std::unique_ptr<LlmBackend> make_replay_backend(const std::string& jsonl_path, std::string& error) {
  std::ifstream file(jsonl_path);
  if (!file) {
    error = "cannot open " + jsonl_path;
    return nullptr;
  }
  std::map<std::string, std::vector<Record>> records;
  std::string text;
  for (int line = 1; std::getline(file, text); ++line) {
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const json doc = json::parse(text, nullptr, false);
    std::string role;
    Record record;
    std::string why = "not valid JSON";
    if (doc.is_discarded() || !parse_record(doc, role, record, why)) {
      error = jsonl_path + ":" + std::to_string(line) + ": malformed record: " + why;
      return nullptr;
    }
    record.line = line;
    records[role].push_back(std::move(record));
  }
  return std::make_unique<ReplayBackend>(jsonl_path, std::move(records));
}

}  // namespace ahead::planning
