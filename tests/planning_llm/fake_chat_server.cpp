#include "tests/planning_llm/fake_chat_server.hpp"

#include <gtest/gtest.h>

namespace ahead::planning::test {

FakeChatServer::FakeChatServer() {
  // Enough threads for the concurrency test; a short keep-alive so stop() is quick even
  // if a client keeps its connection open.
  server_.new_task_queue = [] { return new httplib::ThreadPool(16); };
  server_.set_keep_alive_timeout(1);
  server_.Post("/v1/chat/completions", [this](const httplib::Request& req, httplib::Response& res) {
    ChatCall call;
    call.at = std::chrono::steady_clock::now();
    call.body = nlohmann::json::parse(req.body, nullptr, false);
    call.has_authorization = req.has_header("Authorization");
    call.authorization = req.get_header_value("Authorization");
    Handler handler;
    {
      std::lock_guard lock(mutex_);
      call.index = static_cast<int>(calls_.size());
      calls_.push_back(call);
      handler = handler_;
    }
    if (handler) {
      handler(call, res);
    } else {
      res.status = 500;
      res.set_content(R"({"error":"no handler"})", "application/json");
    }
  });
  port_ = server_.bind_to_any_port("127.0.0.1");
  EXPECT_GT(port_, 0) << "cannot bind a test port";
  thread_ = std::thread([this] { server_.listen_after_bind(); });
  // stop() is a no-op before the accept loop runs, so wait for it.
  while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

FakeChatServer::~FakeChatServer() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  released_.notify_all();
  server_.stop();
  thread_.join();
}

void FakeChatServer::on_chat(Handler handler) {
  std::lock_guard lock(mutex_);
  handler_ = std::move(handler);
}

std::string FakeChatServer::base_url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }

std::vector<ChatCall> FakeChatServer::calls() const {
  std::lock_guard lock(mutex_);
  return calls_;
}

void FakeChatServer::hold(std::chrono::milliseconds max) {
  std::unique_lock lock(mutex_);
  released_.wait_for(lock, max, [this] { return stopping_; });
}

std::string completion_body(const std::string& content, const std::string& finish_reason) {
  const nlohmann::json body = {
      {"id", "chatcmpl-test"},
      {"object", "chat.completion"},
      {"choices",
       {{{"index", 0}, {"message", {{"role", "assistant"}, {"content", content}}}, {"finish_reason", finish_reason}}}}};
  return body.dump();
}

std::string last_content(const nlohmann::json& body) {
  if (!body.is_object() || !body.contains("messages") || body["messages"].empty()) return "";
  const nlohmann::json content = body["messages"].back().value("content", nlohmann::json());
  if (content.is_string()) return content.get<std::string>();
  // The vision format: the text part of the content parts.
  if (content.is_array()) {
    for (const nlohmann::json& part : content) {
      if (part.value("type", "") == "text") return part.value("text", "");
    }
  }
  return "";
}

// Standard base64 decoding (for checking data: URLs); empty on a bad character.
std::string base64_decode(const std::string& text) {
  static const std::string kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  uint32_t group = 0;
  int bits = 0;
  for (char c : text) {
    if (c == '=') break;
    const size_t v = kAlphabet.find(c);
    if (v == std::string::npos) return "";
    group = (group << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((group >> bits) & 0xff);
    }
  }
  return out;
}

}  // namespace ahead::planning::test
