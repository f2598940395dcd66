#include "planning/action_script.hpp"

#include <cmath>

namespace ahead::planning {

const char* action_name(Action action) {
  switch (action) {
    case Action::kForward: return "FORWARD";
    case Action::kTurnLeft: return "TURN_LEFT";
    case Action::kTurnRight: return "TURN_RIGHT";
    case Action::kWait: return "WAIT";
    case Action::kStop: return "STOP";
  }
  return "?";
}

bool parse_action(std::string_view name, Action& out) {
  for (Action a : {Action::kForward, Action::kTurnLeft, Action::kTurnRight, Action::kWait, Action::kStop}) {
    if (name == action_name(a)) {
      out = a;
      return true;
    }
  }
  return false;
}

const char* script_error_name(ScriptError error) {
  switch (error) {
    case ScriptError::kNone: return "none";
    case ScriptError::kEmpty: return "empty script";
    case ScriptError::kTooLong: return "more than 16 primitives";
    case ScriptError::kValueOutOfRange: return "value outside the action space";
    case ScriptError::kTurnNotMultiple: return "turn not a multiple of 15 deg";
    case ScriptError::kStopNotLast: return "STOP before the end";
    case ScriptError::kNotFinite: return "value not finite";
  }
  return "?";
}

ScriptError validate_primitive(const Primitive& p) noexcept {
  if (!std::isfinite(p.value)) return ScriptError::kNotFinite;
  using A = ActionSpace;
  switch (p.action) {
    case Action::kForward:
      return p.value >= A::kForwardMinM - 1e-4f && p.value <= A::kForwardMaxM + 1e-4f ? ScriptError::kNone
                                                                                      : ScriptError::kValueOutOfRange;
    case Action::kTurnLeft:
    case Action::kTurnRight: {
      if (p.value < A::kTurnMinDeg - 1e-3f || p.value > A::kTurnMaxDeg + 1e-3f) return ScriptError::kValueOutOfRange;
      const float steps = p.value / A::kTurnStepDeg;
      return std::abs(steps - std::round(steps)) < 1e-3f ? ScriptError::kNone : ScriptError::kTurnNotMultiple;
    }
    case Action::kWait:
      return p.value >= A::kWaitMinS - 1e-4f && p.value <= A::kWaitMaxS + 1e-4f ? ScriptError::kNone
                                                                                : ScriptError::kValueOutOfRange;
    case Action::kStop: return ScriptError::kNone;
  }
  return ScriptError::kValueOutOfRange;
}

ScriptError validate_script(const Script& script) noexcept {
  if (script.empty()) return ScriptError::kEmpty;
  for (size_t i = 0; i < script.size(); ++i) {
    if (const ScriptError e = validate_primitive(script[i]); e != ScriptError::kNone) return e;
    if (script[i].action == Action::kStop && i + 1 != script.size()) return ScriptError::kStopNotLast;
  }
  return ScriptError::kNone;
}

void format_script(const Script& script, rt::FixedString<255>& out) noexcept {
  out.clear();
  for (size_t i = 0; i < script.size(); ++i) {
    const Primitive& p = script[i];
    if (i > 0) out.append(" ");
    switch (p.action) {
      case Action::kForward: out.appendf("FORWARD(%.2f)", p.value); break;
      case Action::kTurnLeft:
      case Action::kTurnRight: out.appendf("%s(%.0f)", action_name(p.action), p.value); break;
      case Action::kWait: out.appendf("WAIT(%.2f)", p.value); break;
      case Action::kStop: out.append("STOP"); break;
    }
  }
}

}  // namespace ahead::planning
