// Recording (JSONL through the openai backend and the test server) and replay: the same
// answers with the roles' calls interleaved differently, exact prompt matching with the
// file and line named on a mismatch, running out of records, malformed files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "planning/llm/llm_backend.hpp"
#include "tests/planning_llm/fake_chat_server.hpp"

namespace ahead::planning {
namespace {

using test::ChatCall;
using test::FakeChatServer;

// A fresh temporary JSONL path, removed again at the end of the test.
class TempFile {
 public:
  explicit TempFile(const std::string& stem)
      : path_(
            (std::filesystem::temp_directory_path() / ("ahead_llm_" + stem + "_" + std::to_string(getpid()) + ".jsonl"))
                .string()) {
    std::filesystem::remove(path_);
  }
  ~TempFile() { std::filesystem::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

LlmRequest ask(const std::string& role, const std::string& question) {
  LlmRequest r;
  r.planner_role = role;
  r.schema_name = role + "_answer";
  r.messages = {{"system", "You are the " + role + "."}, {"user", question}};
  return r;
}

// Answers "<model>|<question>"; the question "fail" gets a 400.
void answer_by_model(const ChatCall& call, httplib::Response& res) {
  const std::string question = test::last_content(call.body);
  if (question == "fail") {
    res.status = 400;
    res.set_content(R"({"error":"bad"})", "application/json");
    return;
  }
  res.set_content(test::completion_body(call.body["model"].get<std::string>() + "|" + question), "application/json");
}

OpenAiConfig config_for(const FakeChatServer& server) {
  OpenAiConfig c;
  c.base_url = server.base_url();
  c.brain_model = "brain-model";
  c.cerebellum_model = "cerebellum-model";
  c.api_key_env = "AHEAD_TEST_LLM_KEY_UNSET";
  c.backoff_initial_ms = 20;
  return c;
}

void expect_same(const LlmResponse& replayed, const LlmResponse& recorded) {
  EXPECT_EQ(replayed.ok, recorded.ok);
  EXPECT_EQ(replayed.content, recorded.content);
  EXPECT_EQ(replayed.error, recorded.error);
  EXPECT_EQ(replayed.detail, recorded.detail);
}

// Records, in this order (one line each): brain b1 b2 b3 fail, cerebellum c1 c2.
std::map<std::string, LlmResponse> record_session(const std::string& path) {
  FakeChatServer server;
  server.on_chat(answer_by_model);
  std::string error;
  auto recorder = make_recording_backend(make_openai_backend(config_for(server)), path, error);
  EXPECT_TRUE(recorder) << error;
  std::map<std::string, LlmResponse> answers;
  for (const auto& [role, question] : std::vector<std::pair<std::string, std::string>>{{"brain", "b1"},
                                                                                       {"brain", "b2"},
                                                                                       {"brain", "b3"},
                                                                                       {"brain", "fail"},
                                                                                       {"cerebellum", "c1"},
                                                                                       {"cerebellum", "c2"}}) {
    answers[question] = recorder->complete(ask(role, question));
  }
  return answers;
}

TEST(ReplayBackend, ReplaysRecordedAnswersInAnyCrossRoleOrder) {
  TempFile file("replay");
  const auto recorded = record_session(file.path());
  ASSERT_TRUE(recorded.at("b1").ok);
  EXPECT_EQ(recorded.at("b1").content, "brain-model|b1");
  EXPECT_EQ(recorded.at("c2").content, "cerebellum-model|c2");
  EXPECT_EQ(recorded.at("fail").error, LlmError::kHttpError);

  std::string error;
  auto replay = make_replay_backend(file.path(), error);
  ASSERT_TRUE(replay) << error;
  EXPECT_EQ(replay->name(), "replay");
  for (const auto& [role, question] : std::vector<std::pair<std::string, std::string>>{{"cerebellum", "c1"},
                                                                                       {"brain", "b1"},
                                                                                       {"brain", "b2"},
                                                                                       {"cerebellum", "c2"},
                                                                                       {"brain", "b3"},
                                                                                       {"brain", "fail"}}) {
    SCOPED_TRACE(question);
    const LlmResponse r = replay->complete(ask(role, question));
    expect_same(r, recorded.at(question));
    EXPECT_LT(r.latency_s, 0.01);
  }
}

TEST(ReplayBackend, ConcurrentRecordingReplaysPerRole) {
  TempFile file("concurrent");
  std::map<std::string, std::vector<LlmResponse>> recorded = {{"brain", std::vector<LlmResponse>(5)},
                                                              {"cerebellum", std::vector<LlmResponse>(5)}};
  {
    FakeChatServer server;
    server.on_chat(answer_by_model);
    std::string error;
    auto recorder = make_recording_backend(make_openai_backend(config_for(server)), file.path(), error);
    ASSERT_TRUE(recorder) << error;
    std::vector<std::thread> workers;
    for (auto& [role, answers] : recorded) {
      workers.emplace_back([&recorder, &role, &answers] {
        for (int i = 0; i < 5; ++i) answers[i] = recorder->complete(ask(role, "step " + std::to_string(i)));
      });
    }
    for (std::thread& w : workers) w.join();
  }
  std::string error;
  auto replay = make_replay_backend(file.path(), error);
  ASSERT_TRUE(replay) << error;
  // All cerebellum calls first this time; each role's own order is what matters.
  for (const std::string role : {"cerebellum", "brain"}) {
    for (int i = 0; i < 5; ++i) {
      const LlmResponse r = replay->complete(ask(role, "step " + std::to_string(i)));
      ASSERT_TRUE(r.ok) << r.detail;
      EXPECT_EQ(r.content, role + "-model|step " + std::to_string(i));
      expect_same(r, recorded[role][i]);
    }
  }
}

TEST(ReplayBackend, ChangedPromptIsMismatchNamingFileAndLine) {
  TempFile file("mismatch");
  record_session(file.path());
  std::string error;
  auto replay = make_replay_backend(file.path(), error);
  ASSERT_TRUE(replay) << error;
  ASSERT_TRUE(replay->complete(ask("brain", "b1")).ok);

  const LlmResponse r = replay->complete(ask("brain", "b2 changed"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_NE(r.detail.find(file.path() + ":2:"), std::string::npos) << r.detail;  // b2 is line 2
  EXPECT_NE(r.detail.find("brain"), std::string::npos) << r.detail;
  EXPECT_NE(r.detail.find("message 1"), std::string::npos) << r.detail;  // the system message still matches

  LlmRequest extra_message = ask("brain", "b2");
  extra_message.messages.push_back({"assistant", "more"});
  EXPECT_EQ(replay->complete(extra_message).error, LlmError::kReplayMismatch);
  // A mismatch does not consume the record.
  EXPECT_TRUE(replay->complete(ask("brain", "b2")).ok);
}

TEST(ReplayBackend, RunningOutOfRecordsIsMismatch) {
  TempFile file("exhausted");
  record_session(file.path());
  std::string error;
  auto replay = make_replay_backend(file.path(), error);
  ASSERT_TRUE(replay) << error;
  ASSERT_TRUE(replay->complete(ask("cerebellum", "c1")).ok);
  ASSERT_TRUE(replay->complete(ask("cerebellum", "c2")).ok);
  LlmResponse r = replay->complete(ask("cerebellum", "c3"));
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_NE(r.detail.find("no more recorded exchanges for role cerebellum"), std::string::npos) << r.detail;
  r = replay->complete(ask("navigator", "x"));
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_NE(r.detail.find("navigator"), std::string::npos) << r.detail;
}

TEST(ReplayBackend, MalformedLineNamesFileAndLine) {
  TempFile file("malformed");
  record_session(file.path());
  {
    std::ofstream out(file.path(), std::ios::app);
    out << "\n{\"planner_role\": \"brain\", \"messages\": [\n";  // line 8 (line 7 is blank)
  }
  std::string error;
  EXPECT_FALSE(make_replay_backend(file.path(), error));
  EXPECT_NE(error.find(file.path() + ":8:"), std::string::npos) << error;

  TempFile missing_fields("missing_fields");
  {
    std::ofstream out(missing_fields.path());
    out << R"({"planner_role":"brain","messages":[{"role":"user","content":"q"}]})" << '\n';
  }
  error.clear();
  EXPECT_FALSE(make_replay_backend(missing_fields.path(), error));
  EXPECT_NE(error.find(missing_fields.path() + ":1:"), std::string::npos) << error;
  EXPECT_NE(error.find("response"), std::string::npos) << error;
}

TEST(ReplayBackend, UnreadableFilesAreErrors) {
  std::string error;
  EXPECT_FALSE(make_replay_backend("/nonexistent/ahead/replay.jsonl", error));
  EXPECT_NE(error.find("/nonexistent/ahead/replay.jsonl"), std::string::npos) << error;

  error.clear();
  FakeChatServer server;
  EXPECT_FALSE(make_recording_backend(make_openai_backend(config_for(server)), "/nonexistent/ahead/rec.jsonl", error));
  EXPECT_NE(error.find("/nonexistent/ahead/rec.jsonl"), std::string::npos) << error;
}

}  // namespace
}  // namespace ahead::planning
