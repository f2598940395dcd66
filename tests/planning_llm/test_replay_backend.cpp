// Recording (JSONL through the openai backend and the test server) and replay: the same
// answers with the roles' calls interleaved differently, exact prompt matching with the
// file and line named on a mismatch, running out of records, malformed files. Keyed
// replay (planner_role, context_id, path_index): a recording made in one thread order
// replays in another, several threads at once each get their own answers, a mismatch
// names the file, line and key, and a file without the keys (recorded before them)
// still replays in file order per role.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <tuple>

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
  r.messages = {{"system", "You are the " + role + ".", {}}, {"user", question, {}}};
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
  extra_message.messages.push_back({"assistant", "more", {}});
  EXPECT_EQ(replay->complete(extra_message).error, LlmError::kReplayMismatch);
  // A mismatch does not consume the record.
  EXPECT_TRUE(replay->complete(ask("brain", "b2")).ok);
}

// Answers "ok" to anything (the inner backend of a recording).
class OkBackend final : public LlmBackend {
 public:
  LlmResponse complete(const LlmRequest&) override {
    LlmResponse r;
    r.ok = true;
    r.content = "ok";
    return r;
  }
  std::string name() const override { return "ok"; }
};

LlmRequest with_views(uint64_t first_digest) {
  LlmRequest r = ask("brain", "which way?");
  r.context_id = 3;
  r.messages[1].images = {{std::string(1000, 'a'), 224, 224, 1000, first_digest}, {"png", 224, 224, 3, 0xbeef}};
  return r;
}

TEST(ReplayBackend, ImagesAreRecordedBySizeAndDigestAndReplayMatchesOnThem) {
  std::vector<std::string> lines;
  auto recorder = make_recording_backend(std::make_unique<OkBackend>(),
                                         [&lines](std::string line) { lines.push_back(std::move(line)); });
  ASSERT_TRUE(recorder->complete(with_views(0x0123456789abcdefull)).ok);
  ASSERT_EQ(lines.size(), 1u);
  const nlohmann::json record = nlohmann::json::parse(lines[0]);
  EXPECT_FALSE(record["messages"][0].contains("images"));  // a message without images has none
  const nlohmann::json& images = record["messages"][1]["images"];
  ASSERT_EQ(images.size(), 2u);
  EXPECT_EQ(
      images[0],
      (nlohmann::json{{"width", 224}, {"height", 224}, {"png_bytes", 1000}, {"digest", "fnv1a64:0123456789abcdef"}}));
  EXPECT_EQ(images[1]["digest"], "fnv1a64:000000000000beef");
  EXPECT_EQ(lines[0].find("aaaa"), std::string::npos);  // the bytes are not recorded

  std::string error;
  auto replay = make_replay_backend(lines, "rec", error);
  ASSERT_TRUE(replay) << error;
  LlmResponse r = replay->complete(with_views(0x0123456789abcdeeull));  // one pixel changed, say
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_NE(r.detail.find("rec:1: replay mismatch for brain context 3: message 1's images differ from the "
                          "recording: image 1 is 224x224 fnv1a64:0123456789abcdee, the recording's 224x224 "
                          "fnv1a64:0123456789abcdef"),
            std::string::npos)
      << r.detail;
  LlmRequest fewer = with_views(0x0123456789abcdefull);
  fewer.messages[1].images.pop_back();
  r = replay->complete(fewer);
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_NE(r.detail.find("1 images, the recording has 2"), std::string::npos) << r.detail;
  EXPECT_TRUE(replay->complete(with_views(0x0123456789abcdefull)).ok);  // the same views replay

  // A run replay matches the text alone (it has no world to render the views from).
  auto text_only = make_replay_backend(lines, "rec", error, false);
  ASSERT_TRUE(text_only) << error;
  LlmRequest no_views = with_views(0);
  no_views.messages[1].images.clear();
  EXPECT_TRUE(text_only->complete(no_views).ok);
}

TEST(ReplayBackend, AMalformedRecordedImageFailsAtLoadNamingTheField) {
  const std::string good = R"({"planner_role":"brain","messages":[{"role":"user","content":"q","images":[IMAGE]}],)"
                           R"("response":{"ok":true,"content":"a","error":"none","detail":""}})";
  const auto with_image = [&good](const std::string& image) {
    std::string line = good;
    line.replace(line.find("IMAGE"), 5, image);
    return line;
  };
  std::string error;
  EXPECT_TRUE(make_replay_backend(
      {with_image(R"({"width":2,"height":2,"png_bytes":9,"digest":"fnv1a64:00000000000000ff"})")}, "f", error))
      << error;
  const std::vector<std::pair<std::string, std::string>> bad = {
      {R"("png")", "an image is not an object"},
      {R"({"width":0,"height":2,"png_bytes":9,"digest":"fnv1a64:00000000000000ff"})", "width is not an integer"},
      {R"({"width":2,"height":-2,"png_bytes":9,"digest":"fnv1a64:00000000000000ff"})", "height is not an integer"},
      {R"({"width":2,"height":2,"digest":"fnv1a64:00000000000000ff"})", "png_bytes is not an integer"},
      {R"({"width":2,"height":2,"png_bytes":9,"digest":"md5:00"})", "digest is not"},
      {R"({"width":2,"height":2,"png_bytes":9,"digest":"fnv1a64:00000000000000FG"})", "digest is not"},
  };
  for (const auto& [image, why] : bad) {
    error.clear();
    EXPECT_FALSE(make_replay_backend({with_image(image)}, "f", error)) << image;
    EXPECT_NE(error.find("f:1: malformed record: "), std::string::npos) << error;
    EXPECT_NE(error.find(why), std::string::npos) << image << " -> " << error;
  }
  error.clear();
  std::string not_array = good;
  not_array.replace(not_array.find("[IMAGE]"), 7, "{}");
  EXPECT_FALSE(make_replay_backend({not_array}, "f", error));
  EXPECT_NE(error.find("images are not an array"), std::string::npos) << error;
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

// ---------------------------------------------------------------------------------
// Keyed replay.

std::string answer_for(const std::string& role, uint64_t context_id, int path_index, int nth) {
  return role + " " + std::to_string(context_id) + "/" + std::to_string(path_index) + " #" + std::to_string(nth);
}

// The recording's inner backend: answers what the request was for and how often that key
// was asked before (answer_for), so a replayed answer shows which record it came from.
class KeyEcho final : public LlmBackend {
 public:
  LlmResponse complete(const LlmRequest& request) override {
    int nth = 0;
    {
      std::lock_guard lock(mutex_);
      nth = asked_[{request.planner_role, request.context_id, request.path_index}]++;
    }
    LlmResponse r;
    r.ok = true;
    r.content = answer_for(request.planner_role, request.context_id, request.path_index, nth);
    return r;
  }
  std::string name() const override { return "key-echo"; }

 private:
  std::mutex mutex_;
  std::map<std::tuple<std::string, uint64_t, int>, int> asked_;
};

std::unique_ptr<LlmBackend> key_recorder(const std::string& path) {
  std::string error;
  auto recorder = make_recording_backend(std::make_unique<KeyEcho>(), path, error);
  EXPECT_TRUE(recorder) << error;
  return recorder;
}

std::unique_ptr<LlmBackend> replay_of(const std::string& path) {
  std::string error;
  auto replay = make_replay_backend(path, error);
  EXPECT_TRUE(replay) << error;
  return replay;
}

// The same prompt for every path: only the key tells the records apart.
LlmRequest keyed(const std::string& role, uint64_t context_id, int path_index, const std::string& question = "plan") {
  LlmRequest r = ask(role, question);
  r.context_id = context_id;
  r.path_index = path_index;
  return r;
}

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(KeyedReplay, ARecordingInOneThreadOrderReplaysInAnother) {
  TempFile file("keyed_order");
  {
    auto recorder = key_recorder(file.path());
    ASSERT_TRUE(recorder);
    ASSERT_TRUE(recorder->complete(keyed("brain", 1, -1)).ok);
    for (int k : {3, 0, 4, 1, 2}) ASSERT_TRUE(recorder->complete(keyed("cerebellum", 1, k)).ok);
    ASSERT_TRUE(recorder->complete(keyed("brain", 2, -1)).ok);
    for (int k : {4, 2, 0, 3, 1}) ASSERT_TRUE(recorder->complete(keyed("cerebellum", 2, k)).ok);
  }
  // Every line carries its key.
  const std::vector<std::string> lines = lines_of(file.path());
  ASSERT_EQ(lines.size(), 12u);
  const auto second = nlohmann::json::parse(lines[1]);
  EXPECT_EQ(second.at("planner_role"), "cerebellum");
  EXPECT_EQ(second.at("context_id"), 1);
  EXPECT_EQ(second.at("path_index"), 3);
  EXPECT_EQ(nlohmann::json::parse(lines[0]).at("path_index"), -1);

  auto replay = replay_of(file.path());
  ASSERT_TRUE(replay);
  for (uint64_t context : {1u, 2u}) {
    for (int k = 0; k < 5; ++k) {
      const LlmResponse r = replay->complete(keyed("cerebellum", context, k));
      ASSERT_TRUE(r.ok) << r.detail;
      EXPECT_EQ(r.content, answer_for("cerebellum", context, k, 0));
    }
  }
  for (uint64_t context : {2u, 1u}) {  // the Brain's too, in another order
    const LlmResponse r = replay->complete(keyed("brain", context, -1));
    ASSERT_TRUE(r.ok) << r.detail;
    EXPECT_EQ(r.content, answer_for("brain", context, -1, 0));
  }
}

TEST(KeyedReplay, RecordsOfTheSameKeyAreTakenInFileOrder) {
  TempFile file("keyed_twice");
  {
    auto recorder = key_recorder(file.path());
    ASSERT_TRUE(recorder);
    for (int i = 0; i < 3; ++i) {  // the same context asked three times, another key between
      ASSERT_TRUE(recorder->complete(keyed("cerebellum", 7, 2)).ok);
      ASSERT_TRUE(recorder->complete(keyed("cerebellum", 7, 1)).ok);
    }
  }
  auto replay = replay_of(file.path());
  ASSERT_TRUE(replay);
  for (int nth = 0; nth < 3; ++nth)
    EXPECT_EQ(replay->complete(keyed("cerebellum", 7, 2)).content, answer_for("cerebellum", 7, 2, nth));
  for (int nth = 0; nth < 3; ++nth)
    EXPECT_EQ(replay->complete(keyed("cerebellum", 7, 1)).content, answer_for("cerebellum", 7, 1, nth));
  const LlmResponse r = replay->complete(keyed("cerebellum", 7, 2));
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_EQ(r.detail,
            file.path() + ": no more recorded exchanges for role cerebellum context 7 path 2 (all 3 replayed)");
}

// One thread per path, as the parallel Cerebellum workers, both when recording and when
// replaying (started in the other order); each gets its own answers.
TEST(KeyedReplay, ThreadsAskingAtOnceEachGetTheirOwnAnswers) {
  constexpr int kPaths = 5;
  constexpr uint64_t kContexts = 40;
  TempFile file("keyed_threads");
  {
    auto recorder = key_recorder(file.path());
    ASSERT_TRUE(recorder);
    std::vector<std::thread> workers;
    for (int k = 0; k < kPaths; ++k) {
      workers.emplace_back([&recorder, k] {
        for (uint64_t c = 1; c <= kContexts; ++c) recorder->complete(keyed("cerebellum", c, k));
      });
    }
    for (std::thread& w : workers) w.join();
  }
  ASSERT_EQ(lines_of(file.path()).size(), kPaths * kContexts);
  auto replay = replay_of(file.path());
  ASSERT_TRUE(replay);
  std::atomic<int> ok{0};
  std::vector<std::string> first_wrong(kPaths);
  std::vector<std::thread> workers;
  for (int k = kPaths - 1; k >= 0; --k) {
    workers.emplace_back([&, k] {
      for (uint64_t c = 1; c <= kContexts; ++c) {
        const LlmResponse r = replay->complete(keyed("cerebellum", c, k));
        if (r.ok && r.content == answer_for("cerebellum", c, k, 0)) {
          ++ok;
        } else if (first_wrong[k].empty()) {
          first_wrong[k] = r.ok ? r.content : r.detail;
        }
      }
    });
  }
  for (std::thread& w : workers) w.join();
  EXPECT_EQ(ok.load(), kPaths * static_cast<int>(kContexts));
  for (int k = 0; k < kPaths; ++k) EXPECT_EQ(first_wrong[k], "") << "path " << k;
}

TEST(KeyedReplay, AMismatchNamesFileLineAndKeyAMissingKeyNamesTheKey) {
  TempFile file("keyed_mismatch");
  {
    auto recorder = key_recorder(file.path());
    ASSERT_TRUE(recorder);
    recorder->complete(keyed("brain", 12, -1));                                  // line 1
    for (int k = 0; k < 4; ++k) recorder->complete(keyed("cerebellum", 12, k));  // lines 2-5
  }
  auto replay = replay_of(file.path());
  ASSERT_TRUE(replay);
  LlmResponse r = replay->complete(keyed("cerebellum", 12, 3, "a changed prompt"));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_EQ(r.detail,
            file.path() + ":5: replay mismatch for cerebellum context 12 path 3: message 1 differs from the recording");
  LlmRequest extra = keyed("brain", 12, -1);
  extra.messages.push_back({"assistant", "more", {}});
  r = replay->complete(extra);
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_EQ(r.detail, file.path() + ":1: replay mismatch for brain context 12: message 2 differs from the recording");

  r = replay->complete(keyed("cerebellum", 12, 4));
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_EQ(r.detail, file.path() + ": no recorded exchange for cerebellum context 12 path 4");
  r = replay->complete(keyed("cerebellum", 13, 3));
  EXPECT_EQ(r.detail, file.path() + ": no recorded exchange for cerebellum context 13 path 3");
  r = replay->complete(keyed("brain", 13, -1));
  EXPECT_EQ(r.detail, file.path() + ": no recorded exchange for brain context 13");

  // The mismatches consumed nothing.
  EXPECT_EQ(replay->complete(keyed("cerebellum", 12, 3)).content, answer_for("cerebellum", 12, 3, 0));
  EXPECT_EQ(replay->complete(keyed("brain", 12, -1)).content, answer_for("brain", 12, -1, 0));
}

// A file recorded before the key was written (no context_id, no path_index): one
// file-order cursor per role, whatever keys the requests carry.
TEST(KeyedReplay, AKeylessFileStillReplaysInFileOrderPerRole) {
  TempFile file("keyless");
  {
    std::ofstream out(file.path());
    const auto line = [&out](const std::string& role, const std::string& question, const std::string& answer) {
      out << nlohmann::json{{"planner_role", role},
                            {"messages",
                             {{{"role", "system"}, {"content", "You are the " + role + "."}},
                              {{"role", "user"}, {"content", question}}}},
                            {"schema_name", role + "_answer"},
                            {"response", {{"ok", true}, {"content", answer}, {"error", "none"}, {"detail", ""}}}}
                 .dump()
          << '\n';
    };
    line("brain", "b1", "B1");       // line 1
    line("cerebellum", "c1", "C1");  // line 2
    line("cerebellum", "c2", "C2");  // line 3
    line("brain", "b2", "B2");       // line 4
  }
  auto replay = replay_of(file.path());
  ASSERT_TRUE(replay);
  EXPECT_EQ(replay->complete(keyed("cerebellum", 5, 2, "c1")).content, "C1");
  EXPECT_EQ(replay->complete(keyed("brain", 5, -1, "b1")).content, "B1");
  LlmResponse r = replay->complete(keyed("cerebellum", 5, 0, "c2 changed"));
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_EQ(r.detail, file.path() + ":3: replay mismatch for role cerebellum: message 1 differs from the recording");
  EXPECT_EQ(replay->complete(keyed("cerebellum", 9, 4, "c2")).content, "C2");
  EXPECT_EQ(replay->complete(keyed("brain", 6, -1, "b2")).content, "B2");
  r = replay->complete(keyed("cerebellum", 6, 0, "c3"));
  EXPECT_EQ(r.error, LlmError::kReplayMismatch);
  EXPECT_NE(r.detail.find("no more recorded exchanges for role cerebellum"), std::string::npos) << r.detail;
}

TEST(KeyedReplay, ABadKeyFailsAtLoadNamingFileAndLine) {
  const std::string good =
      R"({"planner_role":"brain","context_id":1,"path_index":-1,"messages":[{"role":"user","content":"q"}],)"
      R"("response":{"ok":true,"content":"a","error":"none","detail":""}})";
  const std::string body = R"("messages":[{"role":"user","content":"q"}],)"
                           R"("response":{"ok":true,"content":"a","error":"none","detail":""}})";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {R"({"planner_role":"cerebellum","context_id":"12","path_index":3,)", "context_id"},
      {R"({"planner_role":"cerebellum","context_id":-12,"path_index":3,)", "context_id"},
      {R"({"planner_role":"cerebellum","context_id":1.5,"path_index":3,)", "context_id"},
      {R"({"planner_role":"cerebellum","context_id":12,"path_index":"3",)", "path_index"},
      {R"({"planner_role":"cerebellum","context_id":12,"path_index":-2,)", "path_index"},
      {R"({"planner_role":"cerebellum","context_id":12,)", "context_id without path_index"},
      {R"({"planner_role":"cerebellum","path_index":3,)", "path_index without context_id"},
  };
  for (const auto& [head, why] : bad) {
    SCOPED_TRACE(head);
    TempFile file("bad_key");
    std::ofstream(file.path()) << good << '\n' << head << body << '\n';
    std::string error;
    EXPECT_FALSE(make_replay_backend(file.path(), error));
    EXPECT_EQ(error.rfind(file.path() + ":2: malformed record: ", 0), 0u) << error;
    EXPECT_NE(error.find(why), std::string::npos) << error;
  }
  TempFile file("good_key");
  std::ofstream(file.path()) << good << '\n';
  std::string error;
  EXPECT_TRUE(make_replay_backend(file.path(), error)) << error;
}

}  // namespace
}  // namespace ahead::planning
