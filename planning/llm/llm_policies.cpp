#include "planning/llm/llm_policies.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "planning/offline_planner.hpp"

namespace ahead::planning {
namespace {

constexpr double kNearPersonM = 3.0;  // a person this close is remembered in the history
// No primitive's value is anywhere near this (metres, degrees, seconds): checked before
// the conversion to float, so that every value that reaches validate_script is finite.
constexpr double kMaxScriptValue = 1e6;

using nlohmann::json;

// The JSON object in an answer: the whole text, or inside a ``` fence.
bool answer_json(const std::string& content, json& out, std::string& why) {
  std::string text = content;
  const size_t fence = text.find("```");
  if (fence != std::string::npos) {
    const size_t start = text.find('\n', fence);
    const size_t end = text.find("```", fence + 3);
    if (start != std::string::npos && end != std::string::npos && end > start)
      text = text.substr(start + 1, end - start - 1);
  }
  out = json::parse(text, nullptr, false);  // no exceptions: a number past double's range is an error too
  if (out.is_discarded()) {
    why = "answer is not JSON";
    return false;
  }
  if (!out.is_object()) {
    why = "answer is not a JSON object";
    return false;
  }
  return true;
}

// A failed completion: the error for last_error(), and the status. A replay mismatch has
// its own status: it is not a bad answer but the end of the replay (the workers latch it).
PlannerStatus failure(const LlmResponse& response, std::string& last_error) {
  last_error = std::string(llm_error_name(response.error)) + ": " + response.detail;
  return response.error == LlmError::kReplayMismatch ? PlannerStatus::kReplayMismatch : PlannerStatus::kBackendError;
}

}  // namespace

std::string brain_answer_schema(size_t options) {
  json choices = json::array({"stop"});
  for (size_t k = 1; k <= options; ++k) choices.push_back(std::to_string(k));
  return json{{"type", "object"},
              {"properties", {{"choice", {{"type", "string"}, {"enum", choices}}}, {"reason", {{"type", "string"}}}}},
              {"required", {"choice", "reason"}},
              {"additionalProperties", false}}
      .dump();
}

std::string cerebellum_answer_schema() {
  json actions = json::array();
  for (Action a : {Action::kForward, Action::kTurnLeft, Action::kTurnRight, Action::kWait, Action::kStop}) {
    actions.push_back(action_name(a));
  }
  const json primitive = {
      {"type", "object"},
      {"properties", {{"action", {{"type", "string"}, {"enum", actions}}}, {"value", {{"type", "number"}}}}},
      {"required", {"action", "value"}},
      {"additionalProperties", false}};
  return json{{"type", "object"},
              {"properties", {{"script", {{"type", "array"}, {"items", primitive}}}}},
              {"required", {"script"}},
              {"additionalProperties", false}}
      .dump();
}

bool parse_brain_answer(const std::string& content, size_t options, BrainDecision& out, std::string& why,
                        std::string* reason) {
  json j;
  if (!answer_json(content, j, why)) return false;
  if (!j.contains("choice")) {
    why = "answer has no choice";
    return false;
  }
  if (reason != nullptr) {
    reason->clear();
    if (j.contains("reason") && j["reason"].is_string()) {
      *reason = rt::utf8_prefix(j["reason"].get<std::string>(), kMaxBrainReasonBytes);
      for (char& ch : *reason) {
        if (static_cast<unsigned char>(ch) < 0x20) ch = '?';
      }
    }
  }
  const json& c = j["choice"];
  long index = -1;
  if (c.is_string() && c.get<std::string>() == "stop") {
    out.kind = BrainDecision::Kind::kStop;
    return true;
  }
  if (c.is_number_integer()) {
    index = c.get<long>();
  } else if (c.is_string()) {
    try {
      size_t used = 0;
      index = std::stol(c.get<std::string>(), &used);
      if (used != c.get<std::string>().size()) index = -1;
    } catch (const std::exception&) {
      index = -1;
    }
  }
  if (index < 1 || static_cast<size_t>(index) > options) {
    why = "choice " + c.dump() + " is not an option (1.." + std::to_string(options) + " or stop)";
    return false;
  }
  out.kind = BrainDecision::Kind::kPath;
  out.choice = static_cast<uint8_t>(index - 1);
  return true;
}

bool parse_cerebellum_answer(const std::string& content, Script& out, std::string& why) {
  json j;
  if (!answer_json(content, j, why)) return false;
  if (!j.contains("script") || !j["script"].is_array()) {
    why = "answer has no script array";
    return false;
  }
  Script script;  // out changes only when the whole answer is valid
  for (const json& p : j["script"]) {
    if (!p.is_object() || !p.contains("action") || !p["action"].is_string()) {
      why = "a primitive without an action";
      return false;
    }
    Primitive primitive;
    if (!parse_action(p["action"].get<std::string>(), primitive.action)) {
      std::string name = p["action"].get<std::string>();
      for (char& c : name) {  // the reason is one line, whatever the model wrote
        if (static_cast<unsigned char>(c) < 0x20) c = '?';
      }
      why = "action '" + name + "' is outside the action space";
      return false;
    }
    if (primitive.action != Action::kStop) {
      if (!p.contains("value") || !p["value"].is_number()) {
        why = std::string(action_name(primitive.action)) + " without a numeric value";
        return false;
      }
      // Range first: a double past float's range would become inf (or 0) in the cast.
      const double value = p["value"].get<double>();
      if (!std::isfinite(value) || std::abs(value) > kMaxScriptValue) {
        why = std::string(action_name(primitive.action)) + " value " + p["value"].dump() + " is out of range";
        return false;
      }
      primitive.value = static_cast<float>(value);
    }
    if (!script.push_back(primitive)) {
      why = "more than 16 primitives";
      return false;
    }
  }
  if (const ScriptError e = validate_script(script); e != ScriptError::kNone) {
    why = script_error_name(e);
    return false;
  }
  out = script;
  return true;
}

void LlmBrainPolicy::reset(const hal::Mission& mission) {
  mission_ = mission;
  route_index_ = 0;
  history_ = BrainHistory{};
  choice_.clear();
  since_choice_ = ExecutedSteps{};
  last_error_.clear();
  view_error_logged_ = false;
  stats_ = PromptStats{};
}

void LlmBrainPolicy::remember(const std::string& entry) {
  const size_t budget_chars = 4 * options_.history_budget_tokens;
  history_.entries += (history_.entries.empty() ? "" : "; ") + entry;
  // Condense: drop the oldest entries until the history fits its token budget.
  while (history_.entries.size() > budget_chars) {
    const size_t cut = history_.entries.find("; ");
    history_.entries = cut == std::string::npos ? history_.entries.substr(history_.entries.size() - budget_chars)
                                                : history_.entries.substr(cut + 2);
  }
}

// One view per option, toward its waypoint, labelled with the option's number (a view no
// longer kept is sent blank and says so, so the images stay in option order).
bool LlmBrainPolicy::attach_views(const DecisionContext& context, ChatMessage& message) {
  const auto started = std::chrono::steady_clock::now();
  const int px = options_.image_px;
  const double scale = px / 224.0;
  const auto label = [&](const std::string& text, cv::Point at) {
    cv::putText(view_, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.9 * scale, cv::Scalar(0, 0, 0),
                std::max(1, static_cast<int>(5 * scale)));
    cv::putText(view_, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.9 * scale, cv::Scalar(255, 255, 255),
                std::max(1, static_cast<int>(2 * scale)));
  };
  for (size_t k = 0; k < context.options.size(); ++k) {
    const hal::Point2& end = context.options[k].path.waypoint;  // both in the odometry frame
    const double bearing_rad =
        hal::wrap_angle(std::atan2(end.y_m - context.pose.y_m, end.x_m - context.pose.x_m) - context.pose.yaw_rad);
    std::string why;
    if (!views_->view(context.stamp_ns, bearing_rad, px, view_, why)) {
      ++stats_.views_missing;
      if (!view_error_logged_) spdlog::warn("Brain: option {}'s view: {}; sent blank", k + 1, why);
      view_error_logged_ = true;
      view_.create(px, px, CV_8UC3);
      view_.setTo(cv::Scalar(0, 0, 0));
      label("no view", cv::Point(px / 4, px / 2));
    }
    label(std::to_string(k + 1), cv::Point(static_cast<int>(8 * scale), static_cast<int>(30 * scale)));
    ChatImage image;
    image.width_px = view_.cols;
    image.height_px = view_.rows;
    uint64_t digest = 0xcbf29ce484222325ull;  // FNV-1a 64 over the size and the BGR rows
    const auto mix = [&digest](const unsigned char* bytes, size_t n) {
      for (size_t i = 0; i < n; ++i) digest = (digest ^ bytes[i]) * 0x100000001b3ull;
    };
    const int32_t size[2] = {view_.cols, view_.rows};
    mix(reinterpret_cast<const unsigned char*>(size), sizeof size);
    for (int r = 0; r < view_.rows; ++r) mix(view_.ptr<unsigned char>(r), static_cast<size_t>(view_.cols) * 3);
    image.pixel_digest = digest;
    std::vector<unsigned char> png;
    if (!cv::imencode(".png", view_, png) || png.empty()) {
      last_error_ = "option " + std::to_string(k + 1) + "'s view could not be encoded as PNG";
      return false;
    }
    image.png.assign(png.begin(), png.end());
    image.png_bytes = image.png.size();
    stats_.images += 1;
    stats_.image_bytes += image.png_bytes;
    message.images.push_back(std::move(image));
  }
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  stats_.render_s += took_s;
  stats_.render_s_max = std::max(stats_.render_s_max, took_s);
  return true;
}

PlannerStatus LlmBrainPolicy::decide(const DecisionContext& context, BrainDecision& out) {
  advance_route_index(mission_, context.pose.x_m, context.pose.y_m, options_.subgoal_reached_m, route_index_);
  since_choice_.add(context.executed);
  BrainHistory shown = history_;
  if (!choice_.empty()) shown.previous_plan = describe_previous_plan(choice_, since_choice_);
  LlmRequest request;
  request.planner_role = "brain";
  request.context_id = context.id;
  request.path_index = -1;  // the Brain sees all paths
  ChatMessage message{"user", render_brain_prompt(context, mission_, route_index_, shown, options_.images), {}};
  if (options_.images && views_ != nullptr && !attach_views(context, message)) return PlannerStatus::kBackendError;
  const uint64_t tokens = (message.content.size() + 3) / 4;
  stats_.requests += 1;
  stats_.text_tokens += tokens;
  stats_.text_tokens_max = std::max(stats_.text_tokens_max, tokens);
  request.messages.push_back(std::move(message));
  request.schema_name = "brain_choice";
  request.json_schema = brain_answer_schema(context.options.size());
  const LlmResponse response = backend_.complete(request);
  if (!response.ok) return failure(response, last_error_);
  std::string why;
  if (!parse_brain_answer(response.content, context.options.size(), out, why, &reason_)) {
    last_error_ = "invalid answer: " + why;
    return PlannerStatus::kInvalidAnswer;
  }
  // The history keeps the places passed and what was met there: the risk of the path
  // taken and the people close by (the paper's "key observations").
  char at[64];
  std::snprintf(at, sizeof at, "(%.1f, %.1f)", context.pose.x_m, context.pose.y_m);
  const std::string where = std::string("at ") + at + " ";
  std::string seen;
  size_t near = 0;
  for (const PersonNearby& p : context.people) {
    near += std::hypot(p.position.x_m - context.pose.x_m, p.position.y_m - context.pose.y_m) <= kNearPersonM;
  }
  if (near > 0) seen = ", " + std::to_string(near) + (near == 1 ? " person" : " people") + " within 3 m";
  if (out.kind == BrainDecision::Kind::kStop) {
    remember(where + "stopped" + seen);
  } else {
    const PathOption& taken = context.options[out.choice];
    const std::string risk =
        context.risk_available ? std::string(", risk ") + risk_level_name(taken.summary.level) : std::string();
    choice_ = std::string(taken.path.direction.view()) + risk + ", from " + at;
    since_choice_ = ExecutedSteps{};
    remember(where + "took " + std::string(taken.path.direction.view()) + risk + seen);
  }
  return PlannerStatus::kOk;
}

std::string LlmBrainPolicy::last_error() const { return last_error_; }

PlannerStatus LlmCerebellumPolicy::write(const CerebellumRequest& request, Script& out) {
  LlmRequest llm;
  llm.planner_role = "cerebellum";
  llm.context_id = request.context_id;
  llm.path_index = request.option_index;
  llm.messages = {{"user", render_cerebellum_prompt(request.as_context(), 0), {}}};
  llm.schema_name = "action_script";
  llm.json_schema = cerebellum_answer_schema();
  const LlmResponse response = backend_.complete(llm);
  if (!response.ok) return failure(response, last_error_);
  std::string why;
  if (!parse_cerebellum_answer(response.content, out, why)) {
    last_error_ = "invalid answer: " + why;
    return PlannerStatus::kInvalidAnswer;
  }
  return PlannerStatus::kOk;
}

std::string LlmCerebellumPolicy::last_error() const { return last_error_; }

}  // namespace ahead::planning
