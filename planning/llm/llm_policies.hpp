// The Brain and Cerebellum policies on an LLM backend (openai or replay): render the
// prompt (planning/prompt_templates.hpp), ask the backend with a JSON schema for the
// answer, parse and validate it. Anything outside the allowed answers (an option that
// does not exist, an action outside the action space, malformed JSON) is rejected: the
// worker reports it and the loop falls back. A replay backend's mismatch is its own
// status (kReplayMismatch): the run has diverged from its recording. Runs on the planner
// threads.
#pragma once

#include <atomic>
#include <string>

#include "hal/view_camera.hpp"
#include "planning/llm/llm_backend.hpp"
#include "planning/planner_workers.hpp"
#include "planning/prompt_templates.hpp"

namespace ahead::planning {

// Parsers of the models' answers (tolerant of a ```json fence, strict about content).
// reason (if not null) gets the Brain's "reason" on one line (control characters as
// '?'), at most kMaxBrainReasonBytes cut at a character boundary; empty when the answer
// has none.
[[nodiscard]] bool parse_brain_answer(const std::string& content, size_t options, BrainDecision& out, std::string& why,
                                      std::string* reason = nullptr);
[[nodiscard]] bool parse_cerebellum_answer(const std::string& content, Script& out, std::string& why);
std::string brain_answer_schema(size_t options);
std::string cerebellum_answer_schema();

struct LlmBrainOptions {
  size_t history_budget_tokens = 300;  // the condensed history, at ~4 characters per token
  double subgoal_reached_m = OfflineBrainParams{}.subgoal_reached_m;  // a route sub-goal is passed this close
  // v_k: the prompt says each option's view follows, and with a camera each request
  // carries one image_px x image_px view per option, toward its waypoint, labelled with
  // its number. (A run replay has the text but no camera: its replay skips the images.)
  bool images = false;
  int image_px = 224;
};

class LlmBrainPolicy final : public BrainPolicy {
 public:
  // views: renders the options' views (null: none to send).
  explicit LlmBrainPolicy(LlmBackend& backend, const LlmBrainOptions& options = {}, hal::ViewCamera* views = nullptr)
      : backend_(backend), options_(options), views_(views) {}
  void reset(const hal::Mission& mission) override;
  void set_instruction(std::string_view text) override { mission_.instruction.assign(text); }
  PlannerStatus decide(const DecisionContext& context, BrainDecision& out) override;
  // "<llm error>: <detail>" or "invalid answer: <why>"; on the worker thread after
  // decide(), or after the workers stopped.
  std::string last_error() const override;
  std::string reason() const override { return reason_; }
  void abort() noexcept override { backend_.abort(); }
  PromptStats prompt_stats() const override { return stats_; }

 private:
  void remember(const std::string& entry);
  bool attach_views(const DecisionContext& context, ChatMessage& message);  // false: last_error_ says why

  LlmBackend& backend_;
  LlmBrainOptions options_;
  hal::ViewCamera* views_;
  hal::Mission mission_;
  size_t route_index_ = 0;
  BrainHistory history_;
  std::string choice_;          // the last valid choice, as the history words it ("": none yet)
  ExecutedSteps since_choice_;  // what the robot did since
  std::string last_error_;
  std::string reason_;  // the last valid answer's
  bool view_error_logged_ = false;
  PromptStats stats_;
  cv::Mat view_;
};

class LlmCerebellumPolicy final : public CerebellumPolicy {
 public:
  explicit LlmCerebellumPolicy(LlmBackend& backend) : backend_(backend) {}
  PlannerStatus write(const CerebellumRequest& request, Script& out) override;
  std::string last_error() const override;  // as LlmBrainPolicy's
  void abort() noexcept override { backend_.abort(); }

 private:
  LlmBackend& backend_;
  std::string last_error_;
};

}  // namespace ahead::planning
