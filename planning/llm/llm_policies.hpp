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

#include "planning/llm/llm_backend.hpp"
#include "planning/planner_workers.hpp"
#include "planning/prompt_templates.hpp"

namespace ahead::planning {

// Parsers of the models' answers (tolerant of a ```json fence, strict about content).
[[nodiscard]] bool parse_brain_answer(const std::string& content, size_t options, BrainDecision& out, std::string& why);
[[nodiscard]] bool parse_cerebellum_answer(const std::string& content, Script& out, std::string& why);
std::string brain_answer_schema(size_t options);
std::string cerebellum_answer_schema();

class LlmBrainPolicy final : public BrainPolicy {
 public:
  // subgoal_reached_m: a route sub-goal counts as passed this close (as the offline Brain's).
  explicit LlmBrainPolicy(LlmBackend& backend, size_t history_budget_tokens = 300,
                          double subgoal_reached_m = OfflineBrainParams{}.subgoal_reached_m)
      : backend_(backend), history_budget_chars_(4 * history_budget_tokens), subgoal_reached_m_(subgoal_reached_m) {}
  void reset(const hal::Mission& mission) override;
  PlannerStatus decide(const DecisionContext& context, BrainDecision& out) override;
  // "<llm error>: <detail>" or "invalid answer: <why>"; on the worker thread after
  // decide(), or after the workers stopped.
  std::string last_error() const override;
  void abort() noexcept override { backend_.abort(); }

 private:
  void remember(const std::string& entry);

  LlmBackend& backend_;
  size_t history_budget_chars_;
  double subgoal_reached_m_;
  hal::Mission mission_;
  size_t route_index_ = 0;
  BrainHistory history_;
  std::string last_error_;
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
