// Prompt templates for the LLM planners (the text lives in planning/prompts/*.txt and is
// compiled in) and their rendering: {{name}} placeholders replaced by the context, in
// the structure of the paper's Figure 3 (global context, options with risk markers, the
// action space, the required JSON answer). Non-RT (std::string).
#pragma once

#include <map>
#include <string>

#include "hal/mission.hpp"
#include "planning/decision.hpp"

namespace ahead::planning {

const std::string& brain_template();
const std::string& cerebellum_template();

// Replaces every {{key}}; a placeholder without a value is left as it is.
std::string render_template(const std::string& text, const std::map<std::string, std::string>& values);

// What the Brain remembers between decisions (kept by its policy).
struct BrainHistory {
  std::string previous_plan = "none yet";
  std::string entries;  // condensed, most recent last, within the token budget
};

// views_attached: each option's view follows the text as an image (said after the options).
std::string render_brain_prompt(const DecisionContext& context, const hal::Mission& mission, size_t route_index,
                                const BrainHistory& history, bool views_attached = false);
// The previous plan as executed: the choice (as the Brain's history words it) and what the
// robot did since, e.g. "left, 1.7 m, towards an opening, risk none, from (2.0, 1.0);
// executed since: drove 1.6 m, turned 30 deg left, stood 2.0 s (1.5 s held by the safety
// reflex)".
std::string describe_previous_plan(const std::string& choice, const ExecutedSteps& since);
std::string render_cerebellum_prompt(const DecisionContext& context, size_t option);
std::string action_space_text();
// One option as the Brain reads it: "Option 2: forward-left, 1.8 m, towards an opening |
// risk: high (moving person) | ends 3.2 m closer to the next route point".
std::string describe_option(const DecisionContext& context, size_t option, const hal::Mission& mission,
                            size_t route_index);

}  // namespace ahead::planning
