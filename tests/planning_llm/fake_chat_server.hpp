// A local OpenAI-compatible chat-completions server for the backend tests
// (cpp-httplib on 127.0.0.1, a free port). It records every call it gets; the test's
// handler decides the answer.
#pragma once

#include <httplib.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

namespace ahead::planning::test {

struct ChatCall {
  int index = 0;  // 0 for the first call the server got
  std::chrono::steady_clock::time_point at;
  nlohmann::json body;  // discarded when not JSON
  bool has_authorization = false;
  std::string authorization;
};

class FakeChatServer {
 public:
  using Handler = std::function<void(const ChatCall& call, httplib::Response& res)>;

  FakeChatServer();
  ~FakeChatServer();
  FakeChatServer(const FakeChatServer&) = delete;
  FakeChatServer& operator=(const FakeChatServer&) = delete;

  void on_chat(Handler handler);
  std::string base_url() const;  // "http://127.0.0.1:<port>/v1"
  std::vector<ChatCall> calls() const;
  // For handlers that must not answer in time: waits until the server stops (or max),
  // so that stopping does not wait for a sleeping handler.
  void hold(std::chrono::milliseconds max);

 private:
  httplib::Server server_;
  int port_ = -1;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable released_;
  bool stopping_ = false;
  Handler handler_;
  std::vector<ChatCall> calls_;
};

// A chat-completion body with one choice.
std::string completion_body(const std::string& content, const std::string& finish_reason = "stop");
// The content of the last message of a request body ("" if none; with content parts,
// the text part's).
std::string last_content(const nlohmann::json& body);
// Standard base64 decoding (for checking data: URLs); empty on a bad character.
std::string base64_decode(const std::string& text);

}  // namespace ahead::planning::test
