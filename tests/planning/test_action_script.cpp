// The action space A (planning/action_script.hpp) and the script parser the LLM
// Cerebellum answers go through (parse_cerebellum_answer): FORWARD(0.25 .. 1.0 m),
// TURN_LEFT / TURN_RIGHT(15 .. 180 deg in 15 deg steps), WAIT(0.25 .. 3 s), STOP (last
// only), at most 16 primitives. Everything else is rejected, with a reason.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "planning/action_script.hpp"
#include "planning/llm/llm_policies.hpp"

namespace ahead::planning {
namespace {

constexpr Action kAllActions[] = {Action::kForward, Action::kTurnLeft, Action::kTurnRight, Action::kWait,
                                  Action::kStop};

Script script_of(std::initializer_list<Primitive> primitives) {
  Script s;
  for (const Primitive& p : primitives) EXPECT_TRUE(s.push_back(p));
  return s;
}

// {"script": [...]} from (name, value) pairs; value "" leaves the key out.
std::string answer_json(const std::vector<std::pair<std::string, std::string>>& primitives) {
  std::string text = R"({"script": [)";
  for (size_t i = 0; i < primitives.size(); ++i) {
    if (i > 0) text += ", ";
    text += R"({"action": ")" + primitives[i].first + "\"";
    if (!primitives[i].second.empty()) text += R"(, "value": )" + primitives[i].second;
    text += "}";
  }
  return text + "]}";
}

// ---------------------------------------------------------------------------------
// Action names.

TEST(ActionNames, EveryActionRoundTripsThroughItsName) {
  const char* expected[] = {"FORWARD", "TURN_LEFT", "TURN_RIGHT", "WAIT", "STOP"};
  for (size_t i = 0; i < std::size(kAllActions); ++i) {
    EXPECT_STREQ(action_name(kAllActions[i]), expected[i]);
    Action parsed = i == 0 ? Action::kStop : Action::kForward;  // anything else
    ASSERT_TRUE(parse_action(expected[i], parsed)) << expected[i];
    EXPECT_EQ(parsed, kAllActions[i]);
  }
}

TEST(ActionNames, AnythingButTheExactUpperCaseNameIsRejectedAndLeavesTheOutputAlone) {
  for (const char* name : {"", "forward", "Forward", "FORWARD ", " FORWARD", "TURN", "TURN_UP", "BACKWARD", "RUN",
                           "STOP\n", "WAIT()", "FORWARD(0.5)", "TURNLEFT"}) {
    Action out = Action::kWait;
    EXPECT_FALSE(parse_action(name, out)) << "'" << name << "'";
    EXPECT_EQ(out, Action::kWait) << "'" << name << "'";
  }
}

// ---------------------------------------------------------------------------------
// Primitives against the action space.

TEST(ActionSpace, LimitsAreTheOnesOfTheIssue) {
  EXPECT_EQ(ActionSpace::kForwardMinM, 0.25f);
  EXPECT_EQ(ActionSpace::kForwardMaxM, 1.0f);
  EXPECT_EQ(ActionSpace::kTurnMinDeg, 15.0f);
  EXPECT_EQ(ActionSpace::kTurnMaxDeg, 180.0f);
  EXPECT_EQ(ActionSpace::kTurnStepDeg, 15.0f);
  EXPECT_EQ(ActionSpace::kWaitMinS, 0.25f);
  EXPECT_EQ(ActionSpace::kWaitMaxS, 3.0f);
  EXPECT_EQ(kMaxScriptPrimitives, 16u);
  EXPECT_EQ(Script::capacity(), 16u);
}

TEST(ActionSpace, ValuesInsideTheRangesAreValid) {
  for (float m : {0.25f, 0.3f, 0.5f, 0.75f, 0.999f, 1.0f}) {
    EXPECT_EQ(validate_primitive({Action::kForward, m}), ScriptError::kNone) << m;
  }
  for (int deg = 15; deg <= 180; deg += 15) {
    EXPECT_EQ(validate_primitive({Action::kTurnLeft, static_cast<float>(deg)}), ScriptError::kNone) << deg;
    EXPECT_EQ(validate_primitive({Action::kTurnRight, static_cast<float>(deg)}), ScriptError::kNone) << deg;
  }
  for (float s : {0.25f, 0.5f, 1.0f, 1.7f, 3.0f}) {
    EXPECT_EQ(validate_primitive({Action::kWait, s}), ScriptError::kNone) << s;
  }
  EXPECT_EQ(validate_primitive({Action::kStop, 0.0f}), ScriptError::kNone);
}

TEST(ActionSpace, ValuesOutsideTheRangesAreOutOfRange) {
  struct Case {
    Action action;
    float value;
  };
  const Case cases[] = {
      {Action::kForward, 0.0f},     {Action::kForward, 0.2f},     {Action::kForward, 0.249f},
      {Action::kForward, 1.01f},    {Action::kForward, 2.0f},     {Action::kForward, -0.5f},
      {Action::kTurnLeft, 0.0f},    {Action::kTurnLeft, -15.0f},  {Action::kTurnLeft, 195.0f},
      {Action::kTurnLeft, 360.0f},  {Action::kTurnRight, 0.0f},   {Action::kTurnRight, 7.5f},
      {Action::kTurnRight, -90.0f}, {Action::kTurnRight, 181.0f}, {Action::kWait, 0.0f},
      {Action::kWait, 0.2f},        {Action::kWait, -1.0f},       {Action::kWait, 3.25f},
      {Action::kWait, 10.0f},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(validate_primitive({c.action, c.value}), ScriptError::kValueOutOfRange)
        << action_name(c.action) << "(" << c.value << ")";
  }
}

TEST(ActionSpace, TurnsMustBeMultiplesOf15Degrees) {
  for (float deg : {16.0f, 20.0f, 22.5f, 44.0f, 100.0f, 179.0f}) {
    EXPECT_EQ(validate_primitive({Action::kTurnLeft, deg}), ScriptError::kTurnNotMultiple) << deg;
    EXPECT_EQ(validate_primitive({Action::kTurnRight, deg}), ScriptError::kTurnNotMultiple) << deg;
  }
}

TEST(ActionSpace, NonFiniteValuesAreRejected) {
  for (Action a : {Action::kForward, Action::kTurnLeft, Action::kTurnRight, Action::kWait}) {
    for (float v : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
      EXPECT_EQ(validate_primitive({a, v}), ScriptError::kNotFinite) << action_name(a) << "(" << v << ")";
    }
  }
}

TEST(ActionSpace, AnActionOutsideTheEnumIsRejected) {
  for (uint8_t raw : {5, 6, 42, 255}) {
    const Primitive p{static_cast<Action>(raw), 0.5f};
    EXPECT_NE(validate_primitive(p), ScriptError::kNone) << int{raw};
    EXPECT_NE(validate_script(script_of({p})), ScriptError::kNone) << int{raw};
  }
}

// ---------------------------------------------------------------------------------
// Whole scripts.

TEST(Scripts, ValidScriptsValidate) {
  EXPECT_EQ(validate_script(script_of({{Action::kStop, 0}})), ScriptError::kNone);
  EXPECT_EQ(validate_script(script_of(
                {{Action::kForward, 0.5f}, {Action::kTurnLeft, 30}, {Action::kWait, 1.0f}, {Action::kStop, 0}})),
            ScriptError::kNone);
  Script full;
  while (!full.full()) full.push_back({Action::kForward, 1.0f});
  EXPECT_EQ(full.size(), 16u);
  EXPECT_EQ(validate_script(full), ScriptError::kNone);
  full.back() = {Action::kStop, 0};
  EXPECT_EQ(validate_script(full), ScriptError::kNone);
}

TEST(Scripts, EmptyStopNotLastAndBadPrimitivesAreRejected) {
  EXPECT_EQ(validate_script(Script{}), ScriptError::kEmpty);
  EXPECT_EQ(validate_script(script_of({{Action::kStop, 0}, {Action::kForward, 0.5f}})), ScriptError::kStopNotLast);
  EXPECT_EQ(validate_script(script_of({{Action::kForward, 0.5f}, {Action::kStop, 0}, {Action::kStop, 0}})),
            ScriptError::kStopNotLast);
  // One bad primitive anywhere makes the script invalid, with that primitive's reason.
  EXPECT_EQ(validate_script(script_of({{Action::kForward, 0.5f}, {Action::kWait, 5.0f}, {Action::kStop, 0}})),
            ScriptError::kValueOutOfRange);
  EXPECT_EQ(validate_script(script_of({{Action::kForward, 0.5f}, {Action::kForward, 0.5f}, {Action::kTurnRight, 50}})),
            ScriptError::kTurnNotMultiple);
  EXPECT_EQ(validate_script(script_of({{Action::kWait, std::numeric_limits<float>::quiet_NaN()}})),
            ScriptError::kNotFinite);
}

TEST(Scripts, AScriptCannotHoldMoreThan16Primitives) {
  Script s;
  for (int i = 0; i < 16; ++i) ASSERT_TRUE(s.push_back({Action::kWait, 1.0f}));
  EXPECT_FALSE(s.push_back({Action::kWait, 1.0f}));
  EXPECT_EQ(s.size(), 16u);
}

TEST(Scripts, EveryErrorHasItsOwnReason) {
  const ScriptError errors[] = {ScriptError::kNone,
                                ScriptError::kEmpty,
                                ScriptError::kTooLong,
                                ScriptError::kValueOutOfRange,
                                ScriptError::kTurnNotMultiple,
                                ScriptError::kStopNotLast,
                                ScriptError::kNotFinite};
  for (size_t i = 0; i < std::size(errors); ++i) {
    const std::string name = script_error_name(errors[i]);
    EXPECT_NE(name, "?");
    EXPECT_FALSE(name.empty());
    for (size_t j = 0; j < i; ++j) EXPECT_NE(name, script_error_name(errors[j]));
  }
  EXPECT_NE(std::string(script_error_name(ScriptError::kTooLong)).find("16"), std::string::npos);
  EXPECT_NE(std::string(script_error_name(ScriptError::kTurnNotMultiple)).find("15"), std::string::npos);
}

TEST(Scripts, FormatPrintsEachPrimitiveWithItsUnitPrecision) {
  rt::FixedString<255> text;
  format_script(script_of({{Action::kForward, 0.5f},
                           {Action::kTurnLeft, 30},
                           {Action::kTurnRight, 180},
                           {Action::kWait, 1.0f},
                           {Action::kWait, 0.25f},
                           {Action::kStop, 0}}),
                text);
  EXPECT_EQ(text, "FORWARD(0.50) TURN_LEFT(30) TURN_RIGHT(180) WAIT(1.00) WAIT(0.25) STOP");
  format_script(Script{}, text);
  EXPECT_EQ(text, "");
}

TEST(Scripts, TheLongestValidScriptFormatsWithoutTruncation) {
  Script s;
  while (!s.full()) s.push_back({Action::kTurnRight, 180});
  rt::FixedString<255> text;
  format_script(s, text);
  EXPECT_EQ(text.size(), 16u * 15u + 15u);  // "TURN_RIGHT(180)" x 16, 15 spaces
  EXPECT_EQ(text.view().substr(text.size() - 16), " TURN_RIGHT(180)");
}

// ---------------------------------------------------------------------------------
// The answer parser (JSON), what the LLM Cerebellum's scripts go through.

TEST(ScriptParser, ValidScriptsParse) {
  Script s;
  std::string why;
  ASSERT_TRUE(parse_cerebellum_answer(
      answer_json({{"FORWARD", "0.5"}, {"TURN_LEFT", "30"}, {"TURN_RIGHT", "180.0"}, {"WAIT", "2"}, {"STOP", ""}}), s,
      why))
      << why;
  ASSERT_EQ(s.size(), 5u);
  EXPECT_EQ(s[0].action, Action::kForward);
  EXPECT_EQ(s[0].value, 0.5f);
  EXPECT_EQ(s[1].action, Action::kTurnLeft);
  EXPECT_EQ(s[1].value, 30.0f);
  EXPECT_EQ(s[2].action, Action::kTurnRight);
  EXPECT_EQ(s[2].value, 180.0f);
  EXPECT_EQ(s[3].action, Action::kWait);
  EXPECT_EQ(s[3].value, 2.0f);
  EXPECT_EQ(s[4].action, Action::kStop);
  EXPECT_EQ(s[4].value, 0.0f);
}

TEST(ScriptParser, StopNeedsNoValueAndAnyValueGivenIsDropped) {
  Script s;
  std::string why;
  ASSERT_TRUE(parse_cerebellum_answer(answer_json({{"STOP", "5"}}), s, why)) << why;
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].value, 0.0f);
}

TEST(ScriptParser, AJsonFenceAroundTheAnswerIsAccepted) {
  Script s;
  std::string why;
  ASSERT_TRUE(
      parse_cerebellum_answer("```json\n" + answer_json({{"WAIT", "1.0"}, {"FORWARD", "0.75"}}) + "\n```", s, why))
      << why;
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].value, 0.75f);
}

TEST(ScriptParser, SixteenPrimitivesParseSeventeenAreRejected) {
  std::vector<std::pair<std::string, std::string>> primitives(16, {"FORWARD", "0.25"});
  Script s;
  std::string why;
  EXPECT_TRUE(parse_cerebellum_answer(answer_json(primitives), s, why)) << why;
  EXPECT_EQ(s.size(), 16u);
  primitives.push_back({"WAIT", "1"});
  why.clear();
  EXPECT_FALSE(parse_cerebellum_answer(answer_json(primitives), s, why));
  EXPECT_NE(why.find("more than 16"), std::string::npos) << why;
}

struct Rejected {
  const char* label;
  std::string answer;
  const char* reason;  // a fragment the reason must contain
};

TEST(ScriptParser, EveryOutOfRangeUnknownOrMalformedAnswerIsRejectedWithAReason) {
  const Rejected cases[] = {
      {"not json", "FORWARD(0.5) STOP", "not JSON"},
      {"prose around json", "Sure! " + answer_json({{"STOP", ""}}), "not JSON"},
      {"truncated json", R"({"script": [{"action": "FORWARD", "value": 0.5})", "not JSON"},
      {"empty text", "", "not JSON"},
      {"json array", R"([{"action": "STOP"}])", "not a JSON object"},
      {"json string", R"("STOP")", "not a JSON object"},
      {"no script", R"({"actions": []})", "no script"},
      {"script not array", R"j({"script": "FORWARD(0.5)"})j", "no script"},
      {"script object", R"({"script": {"action": "STOP"}})", "no script"},
      {"primitive not object", R"({"script": ["STOP"]})", "without an action"},
      {"no action", R"({"script": [{"value": 0.5}]})", "without an action"},
      {"action not string", R"({"script": [{"action": 1, "value": 0.5}]})", "without an action"},
      {"unknown action", answer_json({{"BACKWARD", "0.5"}}), "outside the action space"},
      {"lower case action", answer_json({{"forward", "0.5"}}), "outside the action space"},
      {"strafe", answer_json({{"FORWARD", "0.5"}, {"STRAFE_LEFT", "0.5"}}), "outside the action space"},
      {"no value", answer_json({{"FORWARD", ""}}), "without a numeric value"},
      {"string value", answer_json({{"WAIT", "\"1.0\""}}), "without a numeric value"},
      {"null value", answer_json({{"TURN_LEFT", "null"}}), "without a numeric value"},
      {"bool value", answer_json({{"FORWARD", "true"}}), "without a numeric value"},
      {"forward too long", answer_json({{"FORWARD", "2.0"}}), "outside the action space"},
      {"forward too short", answer_json({{"FORWARD", "0.1"}}), "outside the action space"},
      {"negative forward", answer_json({{"FORWARD", "-0.5"}}), "outside the action space"},
      {"wait too long", answer_json({{"WAIT", "10"}}), "outside the action space"},
      {"wait too short", answer_json({{"WAIT", "0.1"}}), "outside the action space"},
      {"turn too large", answer_json({{"TURN_RIGHT", "195"}}), "outside the action space"},
      {"turn zero", answer_json({{"TURN_LEFT", "0"}}), "outside the action space"},
      {"turn not multiple", answer_json({{"TURN_LEFT", "20"}}), "multiple of 15"},
      {"huge value", answer_json({{"FORWARD", "1e40"}}), ""},
      {"stop not last", answer_json({{"STOP", ""}, {"FORWARD", "0.5"}}), "STOP before the end"},
      {"empty script", answer_json({}), "empty"},
  };
  for (const Rejected& c : cases) {
    Script s;
    std::string why;
    EXPECT_FALSE(parse_cerebellum_answer(c.answer, s, why)) << c.label;
    EXPECT_FALSE(why.empty()) << c.label;
    EXPECT_NE(why.find(c.reason), std::string::npos) << c.label << ": " << why;
  }
}

// format_script -> (its tokens as JSON) -> parse_cerebellum_answer: the same script, for
// every valid value on the formatter's precision.
TEST(ScriptParser, FormattedScriptsRoundTripThroughTheParser) {
  std::vector<Script> scripts(1);
  auto add = [&](Action a, float value) {
    if (scripts.back().full()) scripts.emplace_back();
    scripts.back().push_back({a, value});
  };
  for (int cm = 25; cm <= 100; cm += 5) add(Action::kForward, static_cast<float>(cm) / 100.0f);
  for (int deg = 15; deg <= 180; deg += 15) {
    add(Action::kTurnLeft, static_cast<float>(deg));
    add(Action::kTurnRight, static_cast<float>(deg));
  }
  for (int cs = 25; cs <= 300; cs += 25) add(Action::kWait, static_cast<float>(cs) / 100.0f);
  add(Action::kStop, 0.0f);
  ASSERT_GE(scripts.size(), 4u);

  for (const Script& original : scripts) {
    ASSERT_EQ(validate_script(original), ScriptError::kNone);
    rt::FixedString<255> text;
    format_script(original, text);
    // "NAME(value)" or "STOP" tokens -> JSON primitives.
    std::vector<std::pair<std::string, std::string>> primitives;
    std::istringstream tokens{std::string(text.view())};
    for (std::string token; tokens >> token;) {
      const size_t open = token.find('(');
      if (open == std::string::npos) {
        primitives.push_back({token, ""});
      } else {
        ASSERT_EQ(token.back(), ')') << token;
        primitives.push_back({token.substr(0, open), token.substr(open + 1, token.size() - open - 2)});
      }
    }
    Script parsed;
    std::string why;
    ASSERT_TRUE(parse_cerebellum_answer(answer_json(primitives), parsed, why)) << text.c_str() << ": " << why;
    ASSERT_EQ(parsed.size(), original.size()) << text.c_str();
    for (size_t i = 0; i < original.size(); ++i) {
      EXPECT_EQ(parsed[i].action, original[i].action) << text.c_str() << " #" << i;
      EXPECT_FLOAT_EQ(parsed[i].value, original[i].value) << text.c_str() << " #" << i;
    }
  }
}

}  // namespace
}  // namespace ahead::planning
