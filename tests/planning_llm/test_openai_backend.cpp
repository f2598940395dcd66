// The OpenAI-compatible backend against a local test server: request body and schema
// placement, Authorization, timeouts, retries and backoff (Retry-After), error mapping,
// parallel requests on the one I/O thread, shutdown, and the API key kept out of details.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "planning/llm/llm_backend.hpp"
#include "tests/planning_llm/fake_chat_server.hpp"

namespace ahead::planning {
namespace {

using test::ChatCall;
using test::FakeChatServer;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr const char* kKeyEnv = "AHEAD_TEST_LLM_KEY";
constexpr const char* kSchema = R"({"type":"object","properties":{"risk":{"type":"number"}},"required":["risk"]})";

OpenAiConfig config_for(const FakeChatServer& server) {
  OpenAiConfig c;
  c.base_url = server.base_url();
  c.brain_model = "brain-model";
  c.cerebellum_model = "cerebellum-model";
  c.api_key_env = kKeyEnv;
  c.connect_timeout_ms = 500;
  c.total_timeout_ms = 2000;
  c.max_retries = 2;
  c.backoff_initial_ms = 20;
  c.backoff_max_ms = 200;
  return c;
}

LlmRequest ask(const std::string& role, const std::string& question) {
  LlmRequest r;
  r.planner_role = role;
  r.messages = {{"system", "You are the " + role + ".", {}}, {"user", question, {}}};
  return r;
}

void reply(httplib::Response& res, int status, const std::string& body) {
  res.status = status;
  res.set_content(body, "application/json");
}

// A server whose answer comes too late: held (until the server stops, at most hold), then 200.
void answer_too_late(FakeChatServer& server, std::chrono::seconds hold) {
  server.on_chat([&server, hold](const ChatCall&, httplib::Response& res) {
    server.hold(hold);
    reply(res, 200, test::completion_body("too late"));
  });
}

double seconds_between(const ChatCall& a, const ChatCall& b) {
  return std::chrono::duration<double>(b.at - a.at).count();
}

TEST(LlmErrorName, NamesEveryError) {
  EXPECT_STREQ(llm_error_name(LlmError::kNone), "none");
  EXPECT_STREQ(llm_error_name(LlmError::kTimeout), "timeout");
  EXPECT_STREQ(llm_error_name(LlmError::kRateLimited), "rate_limited");
  EXPECT_STREQ(llm_error_name(LlmError::kHttpError), "http_error");
  EXPECT_STREQ(llm_error_name(LlmError::kTransport), "transport");
  EXPECT_STREQ(llm_error_name(LlmError::kMalformed), "malformed");
  EXPECT_STREQ(llm_error_name(LlmError::kRefusal), "refusal");
  EXPECT_STREQ(llm_error_name(LlmError::kTruncated), "truncated");
  EXPECT_STREQ(llm_error_name(LlmError::kReplayMismatch), "replay_mismatch");
  EXPECT_STREQ(llm_error_name(LlmError::kConfig), "config");
}

TEST(Base64, EncodesRfc4648VectorsWithPadding) {
  EXPECT_EQ(base64_encode(""), "");
  EXPECT_EQ(base64_encode("f"), "Zg==");
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  EXPECT_EQ(base64_encode("foo"), "Zm9v");
  EXPECT_EQ(base64_encode("foob"), "Zm9vYg==");
  EXPECT_EQ(base64_encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
  std::string every_byte;
  for (int b = 0; b < 256; ++b) every_byte += static_cast<char>(b);
  EXPECT_EQ(test::base64_decode(base64_encode(every_byte)), every_byte);
}

// A message with images goes in the vision format: a text part, then one image_url part
// per image, its bytes as a data:image/png;base64 URL; a message without stays a string.
TEST(OpenAiBackend, ImagesGoAsImageUrlPartsAfterTheText) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) { reply(res, 200, test::completion_body("ok")); });
  auto backend = make_openai_backend(config_for(server));
  LlmRequest request = ask("brain", "which way?");
  std::string first, second;
  for (int b = 0; b < 256; ++b) first += static_cast<char>(b);  // any bytes: the backend does not look inside
  second = "\x89PNG\r\n\x1a\n12";
  request.messages[1].images = {{first, 8, 8, first.size(), 1}, {second, 4, 4, second.size(), 2}};
  ASSERT_TRUE(backend->complete(request).ok);
  const auto calls = server.calls();
  ASSERT_EQ(calls.size(), 1u);
  const nlohmann::json& messages = calls[0].body["messages"];
  ASSERT_EQ(messages.size(), 2u);
  EXPECT_EQ(messages[0]["content"], "You are the brain.");
  const nlohmann::json& parts = messages[1]["content"];
  ASSERT_TRUE(parts.is_array()) << messages[1].dump();
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[0], (nlohmann::json{{"type", "text"}, {"text", "which way?"}}));
  const std::string prefix = "data:image/png;base64,";
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(parts[i + 1]["type"], "image_url");
    const std::string url = parts[i + 1]["image_url"]["url"].get<std::string>();
    ASSERT_EQ(url.rfind(prefix, 0), 0u) << url.substr(0, 40);
    EXPECT_EQ(test::base64_decode(url.substr(prefix.size())), i == 0 ? first : second);
  }
}

// Request body per role and per schema placement -------------------------------------
class SchemaPlacementTest : public testing::TestWithParam<SchemaPlacement> {};

TEST_P(SchemaPlacementTest, SendsModelMessagesSchemaAndKey) {
  ASSERT_EQ(setenv(kKeyEnv, "test-key-123", 1), 0);
  FakeChatServer server;
  server.on_chat([](const ChatCall& call, httplib::Response& res) {
    reply(res, 200, test::completion_body("answer to " + test::last_content(call.body)));
  });
  OpenAiConfig config = config_for(server);
  config.schema_placement = GetParam();
  auto backend = make_openai_backend(config);

  for (const std::string role : {"brain", "cerebellum"}) {
    LlmRequest request = ask(role, "where next?");
    request.schema_name = "risk";
    request.json_schema = kSchema;
    request.temperature = 0.25;
    request.max_tokens = 123;
    const LlmResponse r = backend->complete(request);
    ASSERT_TRUE(r.ok) << r.detail;
    EXPECT_EQ(r.content, "answer to where next?");
    EXPECT_EQ(r.error, LlmError::kNone);
    EXPECT_EQ(r.attempts, 1);
    EXPECT_EQ(r.http_status, 200);
    EXPECT_GT(r.latency_s, 0.0);
  }

  const auto calls = server.calls();
  ASSERT_EQ(calls.size(), 2u);
  const nlohmann::json schema = nlohmann::json::parse(kSchema);
  for (const ChatCall& call : calls) {
    const nlohmann::json& body = call.body;
    ASSERT_FALSE(body.is_discarded());
    const bool brain = call.index == 0;
    EXPECT_EQ(body["model"], brain ? "brain-model" : "cerebellum-model");
    EXPECT_EQ(body["messages"], nlohmann::json::parse(std::string(R"([{"role":"system","content":"You are the )") +
                                                      (brain ? "brain" : "cerebellum") +
                                                      R"(."},{"role":"user","content":"where next?"}])"));
    EXPECT_DOUBLE_EQ(body["temperature"].get<double>(), 0.25);
    EXPECT_EQ(body["max_tokens"], 123);
    EXPECT_TRUE(call.has_authorization);
    EXPECT_EQ(call.authorization, "Bearer test-key-123");

    const bool response_format =
        GetParam() == SchemaPlacement::kResponseFormat || GetParam() == SchemaPlacement::kJsonObject;
    EXPECT_EQ(body.contains("response_format"), response_format);
    EXPECT_EQ(body.contains("json_schema"), GetParam() == SchemaPlacement::kTopLevel);
    EXPECT_EQ(body.contains("guided_json"), GetParam() == SchemaPlacement::kGuidedJson);
    switch (GetParam()) {
      case SchemaPlacement::kResponseFormat:
        EXPECT_EQ(body["response_format"],
                  (nlohmann::json{{"type", "json_schema"},
                                  {"json_schema", {{"name", "risk"}, {"schema", schema}, {"strict", true}}}}));
        break;
      case SchemaPlacement::kTopLevel: EXPECT_EQ(body["json_schema"], schema); break;
      case SchemaPlacement::kGuidedJson: EXPECT_EQ(body["guided_json"], schema); break;
      case SchemaPlacement::kJsonObject:
        EXPECT_EQ(body["response_format"], (nlohmann::json{{"type", "json_object"}}));
        break;
      case SchemaPlacement::kNone: break;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllPlacements, SchemaPlacementTest,
                         testing::Values(SchemaPlacement::kResponseFormat, SchemaPlacement::kTopLevel,
                                         SchemaPlacement::kGuidedJson, SchemaPlacement::kJsonObject,
                                         SchemaPlacement::kNone),
                         [](const testing::TestParamInfo<SchemaPlacement>& param) {
                           switch (param.param) {
                             case SchemaPlacement::kResponseFormat: return "ResponseFormat";
                             case SchemaPlacement::kTopLevel: return "TopLevel";
                             case SchemaPlacement::kGuidedJson: return "GuidedJson";
                             case SchemaPlacement::kJsonObject: return "JsonObject";
                             case SchemaPlacement::kNone: return "None";
                           }
                           return "Unknown";
                         });

TEST(OpenAiBackend, NoAuthorizationHeaderWithoutKey) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) { reply(res, 200, test::completion_body("ok")); });
  ASSERT_EQ(unsetenv(kKeyEnv), 0);
  ASSERT_TRUE(make_openai_backend(config_for(server))->complete(ask("brain", "q")).ok);
  ASSERT_EQ(setenv(kKeyEnv, "", 1), 0);
  ASSERT_TRUE(make_openai_backend(config_for(server))->complete(ask("brain", "q")).ok);
  const auto calls = server.calls();
  ASSERT_EQ(calls.size(), 2u);
  EXPECT_FALSE(calls[0].has_authorization);
  EXPECT_FALSE(calls[1].has_authorization);
}

TEST(OpenAiBackend, ConfigErrorsSendNothing) {
  FakeChatServer server;
  auto backend = make_openai_backend(config_for(server));

  LlmResponse r = backend->complete(ask("pilot", "q"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kConfig);
  EXPECT_NE(r.detail.find("pilot"), std::string::npos) << r.detail;
  EXPECT_EQ(r.attempts, 0);

  LlmRequest bad_schema = ask("brain", "q");
  bad_schema.schema_name = "risk";
  bad_schema.json_schema = "{\"type\": ";
  r = backend->complete(bad_schema);
  EXPECT_EQ(r.error, LlmError::kConfig);
  EXPECT_NE(r.detail.find("risk"), std::string::npos) << r.detail;
  EXPECT_TRUE(server.calls().empty());

  OpenAiConfig bad_url = config_for(server);
  bad_url.base_url = "nothttp://127.0.0.1/v1";
  r = make_openai_backend(bad_url)->complete(ask("brain", "q"));
  EXPECT_EQ(r.error, LlmError::kConfig) << r.detail;
  EXPECT_EQ(r.attempts, 1);  // not retried
}

// Timeouts and retries ---------------------------------------------------------------
TEST(OpenAiBackend, SlowAnswerTimesOutAfterAllRetries) {
  FakeChatServer server;
  answer_too_late(server, 3s);
  OpenAiConfig config = config_for(server);
  config.total_timeout_ms = 300;
  auto backend = make_openai_backend(config);

  const LlmResponse r = backend->complete(ask("brain", "q"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kTimeout) << r.detail;
  EXPECT_EQ(r.attempts, 3);
  EXPECT_EQ(server.calls().size(), 3u);
  // 3 attempts of 300 ms and backoffs of 20 + 40 ms, plus slack for a loaded machine.
  EXPECT_GE(r.latency_s, 0.9);
  EXPECT_LT(r.latency_s, 0.96 + 0.5);
}

TEST(OpenAiBackend, RetryAfterIsHonoured) {
  FakeChatServer server;
  server.on_chat([](const ChatCall& call, httplib::Response& res) {
    if (call.index == 0) {
      res.set_header("Retry-After", "0.3");
      reply(res, 429, R"({"error":{"message":"slow down"}})");
    } else {
      reply(res, 200, test::completion_body("fine"));
    }
  });
  OpenAiConfig config = config_for(server);
  config.backoff_max_ms = 2000;
  const LlmResponse r = make_openai_backend(config)->complete(ask("brain", "q"));
  ASSERT_TRUE(r.ok) << r.detail;
  EXPECT_EQ(r.content, "fine");
  EXPECT_EQ(r.attempts, 2);
  const auto calls = server.calls();
  ASSERT_EQ(calls.size(), 2u);
  EXPECT_GE(seconds_between(calls[0], calls[1]), 0.29);  // not the 20 ms backoff
}

TEST(OpenAiBackend, RetryAfterIsCappedAtBackoffMax) {
  FakeChatServer server;
  server.on_chat([](const ChatCall& call, httplib::Response& res) {
    if (call.index == 0) {
      res.set_header("Retry-After", "30");
      reply(res, 503, "{}");
    } else {
      reply(res, 200, test::completion_body("fine"));
    }
  });
  OpenAiConfig config = config_for(server);
  config.backoff_max_ms = 100;
  const LlmResponse r = make_openai_backend(config)->complete(ask("brain", "q"));
  ASSERT_TRUE(r.ok) << r.detail;
  EXPECT_EQ(r.attempts, 2);
  EXPECT_LT(r.latency_s, 1.0);
}

TEST(OpenAiBackend, BackoffDoublesUpToTheCap) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) { reply(res, 500, "{}"); });
  OpenAiConfig config = config_for(server);
  config.max_retries = 4;
  config.backoff_initial_ms = 50;
  config.backoff_max_ms = 100;
  const LlmResponse r = make_openai_backend(config)->complete(ask("brain", "q"));
  EXPECT_EQ(r.attempts, 5);
  const auto calls = server.calls();
  ASSERT_EQ(calls.size(), 5u);
  EXPECT_GE(seconds_between(calls[0], calls[1]), 0.045);
  EXPECT_GE(seconds_between(calls[1], calls[2]), 0.095);  // doubled
  EXPECT_GE(seconds_between(calls[2], calls[3]), 0.095);
  EXPECT_GE(seconds_between(calls[3], calls[4]), 0.095);
  EXPECT_LT(seconds_between(calls[3], calls[4]), 0.3);  // capped (uncapped: 400 ms)
}

TEST(OpenAiBackend, ServerErrorsAreRetriedUntilSuccess) {
  FakeChatServer server;
  server.on_chat([](const ChatCall& call, httplib::Response& res) {
    if (call.index < 2) {
      reply(res, 500, R"({"error":"busy"})");
    } else {
      reply(res, 200, test::completion_body("third time"));
    }
  });
  const LlmResponse r = make_openai_backend(config_for(server))->complete(ask("cerebellum", "q"));
  ASSERT_TRUE(r.ok) << r.detail;
  EXPECT_EQ(r.content, "third time");
  EXPECT_EQ(r.attempts, 3);
  EXPECT_EQ(r.http_status, 200);
}

TEST(OpenAiBackend, PersistentServerErrorIsHttpError) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) { reply(res, 500, R"({"error":"down"})"); });
  const LlmResponse r = make_openai_backend(config_for(server))->complete(ask("brain", "q"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kHttpError);
  EXPECT_EQ(r.http_status, 500);
  EXPECT_EQ(r.attempts, 3);
  EXPECT_EQ(server.calls().size(), 3u);
  EXPECT_NE(r.detail.find("500"), std::string::npos) << r.detail;
  EXPECT_EQ(r.detail.find('\n'), std::string::npos);
}

TEST(OpenAiBackend, PersistentRateLimitIsRateLimited) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) { reply(res, 429, "{}"); });
  const LlmResponse r = make_openai_backend(config_for(server))->complete(ask("brain", "q"));
  EXPECT_EQ(r.error, LlmError::kRateLimited);
  EXPECT_EQ(r.http_status, 429);
  EXPECT_EQ(r.attempts, 3);
}

TEST(OpenAiBackend, ClientErrorIsNotRetried) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) { reply(res, 400, R"({"error":"bad request"})"); });
  const LlmResponse r = make_openai_backend(config_for(server))->complete(ask("brain", "q"));
  EXPECT_EQ(r.error, LlmError::kHttpError);
  EXPECT_EQ(r.http_status, 400);
  EXPECT_EQ(r.attempts, 1);
  EXPECT_EQ(server.calls().size(), 1u);
}

// Answer parsing ---------------------------------------------------------------------
TEST(OpenAiBackend, MalformedBodiesAreMalformed) {
  for (const std::string body :
       {"this is not json {", R"({"id":"x"})", R"({"choices":[]})", R"({"choices":[{"message":{"content":null}}]})"}) {
    SCOPED_TRACE(body);
    FakeChatServer server;
    server.on_chat([&body](const ChatCall&, httplib::Response& res) { reply(res, 200, body); });
    const LlmResponse r = make_openai_backend(config_for(server))->complete(ask("brain", "q"));
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.error, LlmError::kMalformed);
    EXPECT_EQ(r.attempts, 1);
    EXPECT_EQ(r.http_status, 200);
  }
}

TEST(OpenAiBackend, TruncatedAnswerIsAnErrorWithContent) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) {
    reply(res, 200, test::completion_body("{\"risk\": 0.", "length"));
  });
  const LlmResponse r = make_openai_backend(config_for(server))->complete(ask("brain", "q"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kTruncated);
  EXPECT_EQ(r.content, "{\"risk\": 0.");
  EXPECT_EQ(r.attempts, 1);
}

TEST(OpenAiBackend, RefusalIsRefusal) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) {
    reply(res, 200,
          R"({"choices":[{"message":{"role":"assistant","content":null,"refusal":"I cannot help with that."},)"
          R"("finish_reason":"stop"}]})");
  });
  const LlmResponse r = make_openai_backend(config_for(server))->complete(ask("brain", "q"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kRefusal);
  EXPECT_NE(r.detail.find("I cannot help with that."), std::string::npos) << r.detail;
}

// Transport --------------------------------------------------------------------------
TEST(OpenAiBackend, ConnectionRefusedIsTransport) {
  // A bound socket that never listens: connecting to its port is refused.
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof(address);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&address), length), 0);
  ASSERT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length), 0);

  OpenAiConfig config;
  config.base_url = "http://127.0.0.1:" + std::to_string(ntohs(address.sin_port)) + "/v1";
  config.api_key_env = kKeyEnv;
  config.connect_timeout_ms = 300;
  config.max_retries = 2;
  config.backoff_initial_ms = 20;
  const LlmResponse r = make_openai_backend(config)->complete(ask("brain", "q"));
  close(fd);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.error == LlmError::kTransport || r.error == LlmError::kTimeout) << llm_error_name(r.error);
  EXPECT_EQ(r.attempts, 3);
  EXPECT_EQ(r.http_status, 0);
  EXPECT_LT(r.latency_s, 2.0);
}

// Concurrency and shutdown -----------------------------------------------------------
TEST(OpenAiBackend, ConcurrentRequestsRunInParallel) {
  FakeChatServer server;
  server.on_chat([](const ChatCall& call, httplib::Response& res) {
    std::this_thread::sleep_for(200ms);
    reply(res, 200, test::completion_body("echo:" + test::last_content(call.body)));
  });
  auto backend = make_openai_backend(config_for(server));
  constexpr int kThreads = 6;
  std::vector<LlmResponse> responses(kThreads);
  std::vector<std::thread> threads;
  const auto started = Clock::now();
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back(
        [&, i] { responses[i] = backend->complete(ask(i % 2 ? "brain" : "cerebellum", "q" + std::to_string(i))); });
  }
  for (std::thread& t : threads) t.join();
  const double wall_s = std::chrono::duration<double>(Clock::now() - started).count();
  for (int i = 0; i < kThreads; ++i) {
    ASSERT_TRUE(responses[i].ok) << responses[i].detail;
    EXPECT_EQ(responses[i].content, "echo:q" + std::to_string(i));
    EXPECT_EQ(responses[i].attempts, 1);
  }
  EXPECT_GE(wall_s, 0.2);
  EXPECT_LT(wall_s, 0.6);  // in series: 1.2 s
}

TEST(OpenAiBackend, DestructionEndsInFlightRequests) {
  FakeChatServer server;
  answer_too_late(server, 5s);
  auto backend = make_openai_backend(config_for(server));
  LlmResponse r;
  std::thread caller([&r, b = backend.get()] { r = b->complete(ask("brain", "q")); });
  while (server.calls().empty()) std::this_thread::sleep_for(1ms);
  const auto started = Clock::now();
  backend.reset();
  caller.join();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - started).count(), 1.0);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kTransport);
  EXPECT_EQ(r.attempts, 1);
}

TEST(OpenAiBackend, AbortEndsInFlightRequestsAndRefusesNewOnes) {
  FakeChatServer server;
  answer_too_late(server, 5s);
  auto backend = make_openai_backend(config_for(server));
  LlmResponse r;
  std::thread caller([&r, b = backend.get()] { r = b->complete(ask("brain", "q")); });
  while (server.calls().empty()) std::this_thread::sleep_for(1ms);
  const auto started = Clock::now();
  backend->abort();
  caller.join();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - started).count(), 0.5);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kTransport);
  EXPECT_NE(r.detail.find("aborted"), std::string::npos) << r.detail;
  const LlmResponse later = backend->complete(ask("brain", "q"));  // at once, nothing sent
  EXPECT_EQ(later.error, LlmError::kTransport);
  EXPECT_EQ(server.calls().size(), 1u);
}

TEST(OpenAiBackend, OneDeadlineAcrossAllRetries) {
  FakeChatServer server;
  server.on_chat([](const ChatCall&, httplib::Response& res) { reply(res, 503, R"({"error":"busy"})"); });
  OpenAiConfig config = config_for(server);
  config.max_retries = 100;
  config.backoff_initial_ms = 100;
  config.backoff_max_ms = 100;
  config.request_deadline_ms = 600;
  auto backend = make_openai_backend(config);
  const LlmResponse r = backend->complete(ask("brain", "q"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kHttpError);
  EXPECT_NE(r.detail.find("request deadline (600 ms)"), std::string::npos) << r.detail;
  // About 600 ms of 100 ms backoffs, never 100 retries; no retry starts past the deadline.
  EXPECT_LT(r.latency_s, 0.6 + 0.3);
  EXPECT_GE(r.attempts, 3);
  EXPECT_LE(r.attempts, 7);

  // A slow attempt is cut at the deadline too, not at its own (longer) timeout.
  FakeChatServer slow;
  answer_too_late(slow, 5s);
  config = config_for(slow);
  config.total_timeout_ms = 3000;
  config.request_deadline_ms = 400;
  const LlmResponse cut = make_openai_backend(config)->complete(ask("brain", "q"));
  EXPECT_EQ(cut.error, LlmError::kTimeout) << cut.detail;
  EXPECT_LT(cut.latency_s, 0.4 + 0.3);
}

// The API key ------------------------------------------------------------------------
TEST(OpenAiBackend, ApiKeyNeverInDetailsOrRecording) {
  const std::string key = "sk-AHEAD-SECRET-7f3a9c";
  ASSERT_EQ(setenv(kKeyEnv, key.c_str(), 1), 0);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("ahead_llm_key_" + std::to_string(getpid()) + ".jsonl")).string();
  std::filesystem::remove(path);

  FakeChatServer server;
  // Every error echoes the Authorization header back, as some servers do.
  server.on_chat([&server](const ChatCall& call, httplib::Response& res) {
    const std::string mode = test::last_content(call.body);
    const std::string echo = "Incorrect API key provided: " + call.authorization;
    if (mode == "401") reply(res, 401, nlohmann::json{{"error", {{"message", echo}}}}.dump());
    if (mode == "500") reply(res, 500, echo);
    if (mode == "garbage") reply(res, 200, echo);
    if (mode == "refuse")
      reply(res, 200, nlohmann::json{{"choices", {{{"message", {{"content", nullptr}, {"refusal", echo}}}}}}}.dump());
    if (mode == "slow") {
      server.hold(3s);
      reply(res, 500, echo);
    }
  });
  OpenAiConfig config = config_for(server);
  config.max_retries = 1;
  config.total_timeout_ms = 300;
  std::string error;
  auto backend = make_recording_backend(make_openai_backend(config), path, error);
  ASSERT_TRUE(backend) << error;

  for (const std::string mode : {"401", "500", "garbage", "refuse", "slow"}) {
    SCOPED_TRACE(mode);
    const LlmResponse r = backend->complete(ask("brain", mode));
    EXPECT_FALSE(r.ok);
    EXPECT_FALSE(r.detail.empty());
    EXPECT_EQ(r.detail.find(key), std::string::npos) << r.detail;
    EXPECT_EQ(r.detail.find("7f3a9c"), std::string::npos) << r.detail;
  }
  backend.reset();
  for (const ChatCall& call : server.calls()) EXPECT_EQ(call.authorization, "Bearer " + key);  // it was sent

  std::ifstream file(path);
  std::stringstream recorded;
  recorded << file.rdbuf();
  EXPECT_NE(recorded.str().find("<redacted>"), std::string::npos);  // the echoes were recorded, scrubbed
  EXPECT_EQ(recorded.str().find(key), std::string::npos);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ahead::planning
