// Action scripts: what a Cerebellum writes for a candidate path and the motion executor
// runs. The action space A (fixed, validated, anything else rejected):
//   FORWARD(0.25 .. 1.0 m)   TURN_LEFT / TURN_RIGHT(15 .. 180 deg, in 15 deg steps)
//   WAIT(0.25 .. 3 s)        STOP (arrived: ends the episode; only as the last primitive)
// At most kMaxScriptPrimitives primitives. Trivially copyable (it crosses threads).
#pragma once

#include <cstdint>
#include <string_view>

#include "rt/capacities.hpp"
#include "rt/fixed_string.hpp"
#include "rt/fixed_vector.hpp"

namespace ahead::planning {

enum class Action : uint8_t { kForward, kTurnLeft, kTurnRight, kWait, kStop };

struct Primitive {
  Action action = Action::kWait;
  float value = 0.0f;  // metres (FORWARD), degrees (TURN_*), seconds (WAIT); 0 for STOP
};

using Script = rt::FixedVector<Primitive, kMaxScriptPrimitives>;

// The action space's limits (one place; prompts print them from here).
struct ActionSpace {
  static constexpr float kForwardMinM = 0.25f, kForwardMaxM = 1.0f;
  static constexpr float kTurnMinDeg = 15.0f, kTurnMaxDeg = 180.0f, kTurnStepDeg = 15.0f;
  static constexpr float kWaitMinS = 0.25f, kWaitMaxS = 3.0f;
};

const char* action_name(Action action);  // "FORWARD", "TURN_LEFT", ...
// Parses an action name (exact, upper case); false for anything else.
bool parse_action(std::string_view name, Action& out);

enum class ScriptError : uint8_t {
  kNone,
  kEmpty,
  kTooLong,
  kValueOutOfRange,  // e.g. FORWARD(2.0), WAIT(10)
  kTurnNotMultiple,  // a turn that is not a multiple of 15 deg
  kStopNotLast,
  kNotFinite,
};
const char* script_error_name(ScriptError error);

// One primitive, then a whole script, against the action space.
ScriptError validate_primitive(const Primitive& p) noexcept;
ScriptError validate_script(const Script& script) noexcept;

// "FORWARD(0.50) TURN_LEFT(30) WAIT(1.0) STOP"
void format_script(const Script& script, rt::FixedString<255>& out) noexcept;

}  // namespace ahead::planning
