#include "planning/prompt_templates.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "planning/offline_planner.hpp"
#include "planning/prompt_text.hpp"  // generated from prompts/*.txt

namespace ahead::planning {
namespace {

std::string format(const char* fmt, double a, double b = 0, double c = 0, double d = 0, double e = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a, b, c, d, e);
  return buf;
}

const char* source_phrase(ObstacleSource s) {
  switch (s) {
    case ObstacleSource::kStatic: return "obstacle";
    case ObstacleSource::kMovable: return "standing person";
    case ObstacleSource::kDynamic: return "moving person";
  }
  return "?";
}

}  // namespace

const std::string& brain_template() {
  static const std::string text = kBrainPromptTemplate;
  return text;
}

const std::string& cerebellum_template() {
  static const std::string text = kCerebellumPromptTemplate;
  return text;
}

std::string render_template(const std::string& text, const std::map<std::string, std::string>& values) {
  std::string out;
  out.reserve(text.size() + 512);
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t open = text.find("{{", pos);
    if (open == std::string::npos) break;
    const size_t close = text.find("}}", open + 2);
    if (close == std::string::npos) break;
    out.append(text, pos, open - pos);
    const auto it = values.find(text.substr(open + 2, close - open - 2));
    out += it != values.end() ? it->second : text.substr(open, close + 2 - open);
    pos = close + 2;
  }
  out.append(text, pos, std::string::npos);
  return out;
}

std::string action_space_text() {
  using A = ActionSpace;
  return format("FORWARD(%.2f..%.2f m); ", A::kForwardMinM, A::kForwardMaxM) +
         format("TURN_LEFT(%.0f..%.0f deg, multiples of 15); ", A::kTurnMinDeg, A::kTurnMaxDeg) +
         format("TURN_RIGHT(%.0f..%.0f deg, multiples of 15); ", A::kTurnMinDeg, A::kTurnMaxDeg) +
         format("WAIT(%.2f..%.0f s); ", A::kWaitMinS, A::kWaitMaxS) + "STOP (only when the goal is reached, last). " +
         "At most 16 primitives. Nothing else is executed.";
}

std::string describe_option(const DecisionContext& ctx, size_t k, const hal::Mission& mission, size_t route_index) {
  const PathOption& o = ctx.options[k];
  std::string text = "Option " + std::to_string(k + 1) + ": " + std::string(o.path.direction.view());
  if (ctx.risk_available) {
    text += std::string(" | risk: ") + risk_level_name(o.summary.level);
    std::string sources;
    for (size_t c = 0; c < kObstacleSources; ++c) {
      if (!o.summary.sources[c]) continue;
      sources += (sources.empty() ? "" : ", ") + std::string(source_phrase(static_cast<ObstacleSource>(c)));
    }
    if (!sources.empty()) text += " (" + sources + ")";
  }
  if (mission.route_hint_enabled && !mission.route.empty()) {
    const auto& end = o.path.keypoints.back().position;
    const double progress = OfflineBrain::route_distance_m(mission, route_index, ctx.pose.x_m, ctx.pose.y_m) -
                            OfflineBrain::route_distance_m(mission, route_index, end.x_m, end.y_m);
    text += format(progress >= 0 ? " | ends %.1f m closer to the goal along the route"
                                 : " | ends %.1f m farther from the goal along the route",
                   std::abs(progress));
  }
  return text;
}

std::string describe_previous_plan(const std::string& choice, const ExecutedSteps& since) {
  constexpr double kDeg = 180.0 / std::numbers::pi;
  std::string text = choice + "; executed since: " + format("drove %.1f m", since.driven_m);
  if (since.turned_left_rad * kDeg >= 1.0) text += format(", turned %.0f deg left", since.turned_left_rad * kDeg);
  if (since.turned_right_rad * kDeg >= 1.0) text += format(", turned %.0f deg right", since.turned_right_rad * kDeg);
  if (since.stood_s >= 0.05) {
    text += format(", stood %.1f s", since.stood_s);
    std::string why;
    if (since.reflex_held_s >= 0.05) why = format("%.1f s held by the safety reflex", since.reflex_held_s);
    if (since.fallback_s >= 0.05) {
      why += (why.empty() ? "" : ", ") + format("%.1f s without a plan", since.fallback_s);
    }
    if (!why.empty()) text += " (" + why + ")";
  }
  return text;
}

std::string render_brain_prompt(const DecisionContext& ctx, const hal::Mission& mission, size_t route_index,
                                const BrainHistory& history, bool views_attached) {
  std::string options;
  for (size_t k = 0; k < ctx.options.size(); ++k) options += describe_option(ctx, k, mission, route_index) + "\n";
  if (options.empty()) options = "none (no path is free)\n";
  if (views_attached && !ctx.options.empty()) {
    options +=
        "Each option's camera view toward its end follows as an image, in option order, labelled with its "
        "number.\n";
  }
  options.pop_back();
  std::string route = "not given";
  if (mission.route_hint_enabled && !mission.route.empty()) {
    const size_t i = std::min(route_index, mission.route.size() - 1);
    const auto& w = mission.route[i];
    const double bearing = hal::wrap_angle(std::atan2(w.y_m - ctx.pose.y_m, w.x_m - ctx.pose.x_m) - ctx.pose.yaw_rad);
    route = format("next route point %.1f m away at %.0f deg (left positive); ",
                   std::hypot(w.x_m - ctx.pose.x_m, w.y_m - ctx.pose.y_m), bearing * 180.0 / std::numbers::pi) +
            format("goal %.1f m along the route",
                   OfflineBrain::route_distance_m(mission, route_index, ctx.pose.x_m, ctx.pose.y_m));
  }
  return render_template(brain_template(), {{"instruction", std::string(mission.instruction.view())},
                                            {"route_hint", route},
                                            {"previous_plan", history.previous_plan},
                                            {"history", history.entries.empty() ? "nothing yet" : history.entries},
                                            {"options", options}});
}

std::string render_cerebellum_prompt(const DecisionContext& ctx, size_t k) {
  const PathOption& o = ctx.options[k];
  const double c = std::cos(ctx.pose.yaw_rad), s = std::sin(ctx.pose.yaw_rad);
  std::string keypoints;
  for (size_t l = 0; l < kKeypoints; ++l) {
    const auto& p = o.path.keypoints[l];
    const double dx = p.position.x_m - ctx.pose.x_m, dy = p.position.y_m - ctx.pose.y_m;
    keypoints += std::to_string(l + 1) + ": " +
                 format("(%.2f, %.2f) at %.1f s, free %.2f m left / %.2f m right", c * dx + s * dy, -s * dx + c * dy,
                        p.arrival_s, p.free_left_m, p.free_right_m) +
                 (l + 1 < kKeypoints ? "\n" : "");
  }
  std::string events;
  if (!ctx.risk_available) {
    events = "not available";
  } else {
    for (const RiskEvent& e : o.events) {
      events += "- event " + std::to_string(e.id) + " [" + risk_level_name(e.level) +
                "]: " + std::string(e.description.view()) + "\n";
    }
    if (events.empty()) events = "none\n";
    events.pop_back();
  }
  std::string people;
  for (const PersonNearby& person : ctx.people) {
    const double dx = person.position.x_m - ctx.pose.x_m, dy = person.position.y_m - ctx.pose.y_m;
    const double vx = person.velocity_mps.x_m, vy = person.velocity_mps.y_m;
    auto shown = [](double v) { return std::abs(v) < 0.005 ? 0.0 : v; };  // no "-0.00"
    people += format("- at (%.2f, %.2f), velocity (%.2f, %.2f)\n", shown(c * dx + s * dy), shown(-s * dx + c * dy),
                     shown(c * vx + s * vy), shown(-s * vx + c * vy));
  }
  if (people.empty()) people = "none seen\n";
  people.pop_back();
  const OfflineCerebellumParams detour;  // the offline Cerebellum's limits, stated for the LLM
  return render_template(cerebellum_template(), {{"keypoints", keypoints},
                                                 {"people", people},
                                                 {"events", events},
                                                 {"detour_patience", format("%.0f s", detour.detour_patience_s)},
                                                 {"detour_clearance", format("%.1f m", detour.detour_clearance_m)},
                                                 {"action_space", action_space_text()}});
}

}  // namespace ahead::planning
