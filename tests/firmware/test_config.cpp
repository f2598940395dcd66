// The parameter table and its YAML files: every parameter reachable and distinct, dumps
// that read back to the same values, and one clear error for each kind of bad input.
#include <gtest/gtest.h>

#include <algorithm>

#include <map>
#include <set>
#include <sstream>
#include <string>

#include "firmware_like/config.hpp"
#include "firmware_like/parameters.hpp"
#include "firmware_like/sim_episode.hpp"
#include "sim_hal/scenarios.hpp"

namespace ahead::firmware {
namespace {

std::map<std::string, std::string> values_of(const Parameters& p) {
  std::map<std::string, std::string> out;
  for (const ParamSpec& s : parameter_table()) out[s.name] = s.format(p);
  return out;
}

// An in-range value that differs from the default, as YAML scalar text.
std::string other_value(const ParamSpec& s, const Parameters& defaults) {
  const std::string current = s.format(defaults);
  switch (s.type) {
    case ParamType::kBool: return current == "true" ? "false" : "true";
    case ParamType::kChoice: return s.choices[0] == current ? s.choices[1] : s.choices[0];
    case ParamType::kText: return s.name == "planning.backend" ? "openai" : "other-" + current;
    case ParamType::kReal:
    case ParamType::kInteger: {
      const double v = std::stod(current);
      const double candidate = v == s.max ? s.min : s.max;
      std::ostringstream text;
      text.precision(17);
      text << candidate;
      return text.str();
    }
  }
  return "";
}

TEST(ParameterTable, NamesAreUniqueDescribedAndGroupedForOneYamlMap) {
  std::set<std::string> names;
  std::map<std::string, size_t> last_index_of_group;
  const auto& table = parameter_table();
  ASSERT_GE(table.size(), 150u);
  for (size_t i = 0; i < table.size(); ++i) {
    const ParamSpec& s = table[i];
    EXPECT_TRUE(names.insert(s.name).second) << "declared twice: " << s.name;
    EXPECT_FALSE(s.description.empty()) << s.name;
    // Every prefix's keys are contiguous, so the dump nests each map once.
    for (size_t dot = s.name.find('.'); dot != std::string::npos; dot = s.name.find('.', dot + 1)) {
      const std::string group = s.name.substr(0, dot);
      if (last_index_of_group.count(group)) {
        EXPECT_EQ(last_index_of_group[group], i - 1) << group << " split at " << s.name;
      }
      last_index_of_group[group] = i;
    }
    if (s.type == ParamType::kReal || s.type == ParamType::kInteger) {
      EXPECT_LT(s.min, s.max) << s.name;
    }
  }
}

TEST(ParameterTable, UnitsMatchTheNameSuffix) {
  const std::map<std::string, std::string> suffix_unit = {
      {"_m", "m"},     {"_s", "s"},         {"_ms", "ms"},          {"_mps", "m/s"}, {"_mps2", "m/s^2"},
      {"_rad", "rad"}, {"_radps", "rad/s"}, {"_radps2", "rad/s^2"}, {"_deg", "deg"}, {"_px", "px"}};
  for (const ParamSpec& s : parameter_table()) {
    const std::string leaf = s.name.substr(s.name.rfind('.') + 1);
    const size_t underscore = leaf.rfind('_');
    // "_per_m" and the like are ratios of the same unit (a sigma per metre of depth).
    if (underscore == std::string::npos || leaf.find("_per_") != std::string::npos) continue;
    const auto it = suffix_unit.find(leaf.substr(underscore));
    if (it != suffix_unit.end()) {
      EXPECT_EQ(s.unit, it->second) << s.name;
    }
  }
}

TEST(ParameterTable, DefaultsAreInsideTheirRanges) {
  const Parameters defaults;
  for (const ParamSpec& s : parameter_table()) {
    if (s.type != ParamType::kReal && s.type != ParamType::kInteger) continue;
    const double v = std::stod(s.format(defaults));
    EXPECT_GE(v, s.min) << s.name;
    EXPECT_LE(v, s.max) << s.name;
  }
}

// Each key is bound to its own field: setting it changes its value and no other.
TEST(ParameterTable, EveryParameterReachesItsOwnField) {
  const Parameters defaults;
  const auto before = values_of(defaults);
  for (const ParamSpec& s : parameter_table()) {
    Parameters p;
    std::string error;
    const std::string value = other_value(s, defaults);
    ASSERT_TRUE(apply_setting(s.name + "=" + value, p, error)) << error;
    const auto after = values_of(p);
    for (const auto& [name, text] : after) {
      if (name == s.name) {
        EXPECT_NE(text, before.at(name)) << name << " did not change";
      } else {
        EXPECT_EQ(text, before.at(name)) << "setting " << s.name << " changed " << name;
      }
    }
  }
}

TEST(ConfigYaml, DumpReadsBackToTheSameValues) {
  Parameters changed;
  std::string error;
  for (const char* s : {"robot.max_speed_mps=0.3", "perception.tracker.confirm_hits=3", "sim.route_hint=false",
                        "planning.llm.base_url=http://127.0.0.1:8080/v1", "planning.llm.schema_placement=guided_json",
                        "planning.latency.brain_s=2.25", "planning.risk_compiler.seed_at=0.55",
                        "planning.llm.brain_model='a \"quoted\" name: with colon'"}) {
    ASSERT_TRUE(apply_setting(s, changed, error)) << error;
  }
  for (const Parameters& p : {Parameters{}, changed}) {
    for (bool comments : {true, false}) {
      Parameters read;
      ASSERT_TRUE(apply_config_text(dump_config(p, comments), "dump", read, error)) << error;
      EXPECT_EQ(values_of(read), values_of(p));
      EXPECT_EQ(config_digest(read), config_digest(p));
    }
  }
  EXPECT_NE(config_digest(changed), config_digest(Parameters{}));
  EXPECT_EQ(changed.openai.brain_model, "a \"quoted\" name: with colon");
  EXPECT_EQ(changed.planner_timing.brain_latency_ns, 2'250'000'000);
  EXPECT_FLOAT_EQ(changed.risk_compiler.seed_at, 0.55f);
}

TEST(ConfigYaml, NestedAndDottedKeysAndLaterSourcesWin) {
  Parameters p;
  std::string error;
  ASSERT_TRUE(apply_config_text("robot:\n  radius_m: 0.2\nplanning.brain.risk_penalty_m.high: 6\n", "a.yaml", p, error))
      << error;
  EXPECT_DOUBLE_EQ(p.sim.base.radius_m, 0.2);
  EXPECT_DOUBLE_EQ(p.brain.risk_penalty_m[3], 6.0);
  ASSERT_TRUE(apply_config_text("robot: {radius_m: 0.3}\n", "b.yaml", p, error)) << error;
  EXPECT_DOUBLE_EQ(p.sim.base.radius_m, 0.3);
  ASSERT_TRUE(apply_config_text("", "empty.yaml", p, error)) << error;
  EXPECT_DOUBLE_EQ(p.sim.base.radius_m, 0.3);
}

TEST(ConfigYaml, SharedValuesReachEveryModule) {
  Parameters p;
  std::string error;
  ASSERT_TRUE(apply_setting("robot.radius_m=0.2", p, error));
  ASSERT_TRUE(apply_setting("people.radius_m=0.3", p, error));
  ASSERT_TRUE(apply_setting("robot.max_speed_mps=0.3", p, error));
  resolve_shared(p);
  for (double r : {p.sampling.robot_radius_m, p.pra.agent_radius_m, p.controller.reflex.robot_radius_m})
    EXPECT_EQ(r, 0.2);
  for (double r : {p.sim.crowd.radius_m, p.perception.detector.person_radius_m, p.pra.person_radius_m,
                   p.controller.reflex.person_radius_m, p.sampling.person_radius_m}) {
    EXPECT_EQ(r, 0.3);
  }
  EXPECT_EQ(p.cerebellum.cruise_mps, 0.3);  // plans at the speed the executor can drive
  EXPECT_EQ(p.perception.paths.planned_speed_mps, 0.3);
}

// The defaults after resolving are the modules' own defaults: the default configuration
// runs exactly as the components did before they read the table.
TEST(ConfigYaml, ResolvedDefaultsAreTheModulesDefaults) {
  Parameters p;
  resolve_shared(p);
  const planning::ReflexParams reflex;
  EXPECT_EQ(p.controller.reflex.robot_radius_m, reflex.robot_radius_m);
  EXPECT_EQ(p.controller.reflex.person_radius_m, reflex.person_radius_m);
  EXPECT_EQ(p.controller.reflex.brake_mps2, reflex.brake_mps2);
  EXPECT_EQ(p.controller.reflex.reaction_s, reflex.reaction_s);
  EXPECT_EQ(p.sampling.robot_radius_m, planning::SamplingParams{}.robot_radius_m);
  EXPECT_EQ(p.sampling.person_radius_m, planning::SamplingParams{}.person_radius_m);
  EXPECT_EQ(p.pra.agent_radius_m, planning::AnalyticPraParams{}.agent_radius_m);
  EXPECT_EQ(p.pra.person_radius_m, planning::AnalyticPraParams{}.person_radius_m);
  EXPECT_EQ(p.perception.detector.person_radius_m, perception::DetectorParams{}.person_radius_m);
  EXPECT_EQ(p.sim.crowd.radius_m, sim::CrowdParams{}.radius_m);
  EXPECT_EQ(p.cerebellum.cruise_mps, planning::OfflineCerebellumParams{}.cruise_mps);
  EXPECT_EQ(p.cerebellum.turn_radps, planning::OfflineCerebellumParams{}.turn_radps);
  EXPECT_EQ(p.perception.paths.planned_speed_mps, perception::PathParams{}.planned_speed_mps);
  EXPECT_EQ(p.perception.paths.planned_turn_radps, perception::PathParams{}.planned_turn_radps);
  EXPECT_EQ(p.route_follower.max_angular_radps, planning::RouteFollowerParams{}.max_angular_radps);
}

struct BadCase {
  std::string yaml;
  std::string expect;  // in the error
};

TEST(ConfigYaml, BadInputIsOneLineNamingSourceLineAndKeyAndChangesNothing) {
  const BadCase cases[] = {
      {"robot:\n  radius: 0.2\n", "bad.yaml:2: robot.radius: unknown key (did you mean robot.radius_m?)"},
      {"perception.tracker.gate: 1\n", "did you mean perception.tracker.gate_m?"},
      {"robot:\n  radius_m: wide\n", "bad.yaml:2: robot.radius_m: expects a finite number, got 'wide'"},
      {"perception:\n  tracker:\n    confirm_hits: 2.5\n",
       "bad.yaml:3: perception.tracker.confirm_hits: expects an integer"},
      {"sim.route_hint: maybe\n", "sim.route_hint: expects true or false"},
      {"robot.radius_m: 7\n", "robot.radius_m: 7 is out of range [0.05, 1] m"},
      {"robot.radius_m: .nan\n", "expects a finite number"},
      {"perception.scan.max_map_points: 4096\n", "4096 exceeds the fixed capacity 2048"},
      {"camera.views: 13\n", "13 exceeds the fixed capacity 12"},
      {"perception.sogm.cell_m: 0.1\n", "fixed at compile time (kSogmCellM = 0.12"},
      {"planning.llm.schema_placement: xml\n", "'xml' is not one of response_format | top_level"},
      {"planning.backend: teleport\n", "expected offline, openai or replay:FILE"},
      {"robot:\n  radius_m: [0.1, 0.2]\n", "bad.yaml:2: robot.radius_m: expects a single value, not a list"},
      {"robot:\n  radius_m:\n", "bad.yaml:2: robot.radius_m: has no value"},
      {"robot.radius_m: 0.2\nrobot:\n  radius_m: 0.3\n", "bad.yaml:3: robot.radius_m: set twice"},
      {"robot: [1, 2\n", "bad.yaml:2: malformed YAML"},
      {"robot:\n  radius_m: 0.2\n bad indentation: 1\n", "bad.yaml:3: malformed YAML"},
      {"- a list\n", "bad.yaml:1: expected a map"},
      // Control characters in an echoed key become '?' (found by fuzzing: fuzz/targets/config_yaml.cpp).
      {"robot:\n  \"radius\\u0007\\tm\": 0.2\n", "bad.yaml:2: robot.radius??m: unknown key"},
  };
  for (const BadCase& c : cases) {
    Parameters p;
    std::string error;
    EXPECT_FALSE(apply_config_text(c.yaml, "bad.yaml", p, error)) << c.yaml;
    EXPECT_NE(error.find(c.expect), std::string::npos) << c.yaml << "\n  got: " << error << "\n  want: " << c.expect;
    EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
    EXPECT_TRUE(std::none_of(error.begin(), error.end(), [](char ch) { return static_cast<unsigned char>(ch) < 0x20; }))
        << error;
    EXPECT_EQ(values_of(p), values_of(Parameters{})) << "a rejected file changed values: " << c.yaml;
  }
}

TEST(ConfigYaml, BadSettingsAndInconsistentValues) {
  Parameters p;
  std::string error;
  EXPECT_FALSE(apply_setting("robot.radius_m", p, error));
  EXPECT_NE(error.find("expected name=value"), std::string::npos) << error;
  EXPECT_FALSE(apply_setting("robot.radius_m=[1", p, error));
  EXPECT_NE(error.find("malformed value"), std::string::npos) << error;
  EXPECT_FALSE(apply_setting("robot.max_speed_mps=-1", p, error));
  EXPECT_NE(error.find("--set robot.max_speed_mps=-1: robot.max_speed_mps: -1 is out of range"), std::string::npos)
      << error;

  ConfigSources sources;
  sources.settings = {"sim.crowd.speed_min_mps=2.0", "sim.crowd.speed_max_mps=1.0"};
  Parameters out;
  EXPECT_FALSE(load_parameters(sources, out, error));
  EXPECT_NE(error.find("sim.crowd.speed_min_mps must not exceed sim.crowd.speed_max_mps"), std::string::npos) << error;
  sources.settings = {"planning.pra.medium_at=0.7"};
  EXPECT_FALSE(load_parameters(sources, out, error));
  EXPECT_NE(error.find("planning.pra.medium_at must not exceed planning.pra.high_at"), std::string::npos) << error;
  sources.settings = {"loop.tick_deadline_ms=60"};
  EXPECT_FALSE(load_parameters(sources, out, error));
  EXPECT_NE(error.find("loop.tick_deadline_ms must not exceed loop.period_s"), std::string::npos) << error;
  sources.settings = {"safety.max_scan_age_ms=80"};  // shorter than a camera period: always stale
  EXPECT_FALSE(load_parameters(sources, out, error));
  EXPECT_NE(error.find("sim.camera_period_s must not exceed safety.max_scan_age_ms"), std::string::npos) << error;
  sources.settings = {"planning.latency.brain_s=6"};  // every answer would come too late to be executed
  EXPECT_FALSE(load_parameters(sources, out, error));
  EXPECT_NE(error.find("planning.latency.brain_s must not exceed planning.controller.max_answer_age_s"),
            std::string::npos)
      << error;
  // The supervisor takes its limits from the shared values.
  sources.settings = {"robot.max_linear_accel_mps2=2.5", "planning.controller.max_answer_age_s=3",
                      "planning.llm.request_deadline_ms=3000"};
  ASSERT_TRUE(load_parameters(sources, out, error)) << error;
  EXPECT_EQ(out.failsafe.decel_mps2, 2.5);
  EXPECT_EQ(out.failsafe.max_request_age_ns, 3'000'000'000);

  sources = {};
  sources.files = {"/nonexistent/ahead.yaml"};
  EXPECT_FALSE(load_parameters(sources, out, error));
  EXPECT_NE(error.find("/nonexistent/ahead.yaml: cannot read"), std::string::npos) << error;

  sources = {};
  sources.overrides = {{"--brain-latency", "planning.latency.brain_s", "99"}};
  EXPECT_FALSE(load_parameters(sources, out, error));
  EXPECT_NE(error.find("--brain-latency 99: planning.latency.brain_s: 99 is out of range"), std::string::npos) << error;
}

TEST(ConfigYaml, PrecedenceFilesThenFlagsThenSettings) {
  ConfigSources sources;
  sources.overrides = {{"--brain-latency", "planning.latency.brain_s", "2"}};
  sources.settings = {"planning.latency.brain_s=3"};
  Parameters out;
  std::string error;
  ASSERT_TRUE(load_parameters(sources, out, error)) << error;
  EXPECT_EQ(out.planner_timing.brain_latency_ns, 3'000'000'000);
  sources.settings.clear();
  ASSERT_TRUE(load_parameters(sources, out, error)) << error;
  EXPECT_EQ(out.planner_timing.brain_latency_ns, 2'000'000'000);
}

TEST(ConfigYaml, StageBudgetsComeFromTheTableAndReachTheExecutive) {
  ConfigSources sources;
  sources.settings = {"loop.budget_ms.scan=1.5"};
  Parameters p;
  std::string error;
  ASSERT_TRUE(load_parameters(sources, p, error)) << error;
  EXPECT_EQ(p.stage_budget_ns[static_cast<size_t>(Task::kScan)], 1'500'000);
  EXPECT_EQ(p.stage_budget_ns[static_cast<size_t>(Task::kAgent)], task_spec(Task::kAgent).budget_ns);
  sim::Episode episode;
  ASSERT_TRUE(sim::make_builtin_scenario("empty_corridor", episode, error)) << error;
  SimEpisode run;
  EpisodeOptions options;
  options.agent = "reactive";
  options.params = p;
  ASSERT_TRUE(run.setup(episode, options, &error)) << error;
  bool found = false;
  for (size_t i = 0; i < run.executive().stage_count(); ++i) {
    const rt::StageSpec& spec = run.executive().stage_spec(i);
    if (std::string(spec.name) == "scan") {
      found = true;
      EXPECT_EQ(spec.budget_ns, 1'500'000);
    }
    if (std::string(spec.name) == "agent") {
      EXPECT_EQ(spec.budget_ns, task_spec(Task::kAgent).budget_ns);
    }
  }
  EXPECT_TRUE(found);
  sources.settings = {"loop.budget_ms.agent=60"};
  EXPECT_FALSE(load_parameters(sources, p, error));
  EXPECT_NE(error.find("loop.budget_ms.agent must not exceed loop.period_s"), std::string::npos) << error;
}

TEST(ConfigYaml, ClosestParameterSuggestsTheIntendedKey) {
  EXPECT_EQ(closest_parameter("robot.max_speed"), "robot.max_speed_mps");
  EXPECT_EQ(closest_parameter("baselines.sampling.inflation"), "baselines.sampling.inflation_m");
}

}  // namespace
}  // namespace ahead::firmware
