// Closed loop on the simulated HAL, the whole composition (sim -> perception -> PRA ->
// planners -> selector -> base): its stages as the task table lists them, the paper's
// Figure 1 corridor, determinism of every agent for a seed, and no allocation on the
// loop thread with the planners running.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "firmware_like/sim_episode.hpp"
#include "firmware_like/task_table.hpp"
#include "tests/support/builtin_scenario.hpp"
#include "tests/support/episode_heap_ops.hpp"

namespace ahead::firmware {
namespace {

sim::Episode scenario(const std::string& name) { return test::builtin_scenario(name); }

EpisodeOutcome run_agent(const std::string& scenario_name, const std::string& agent, uint64_t seed = 1,
                         std::vector<hal::Pose2D>* trace = nullptr, double limit_s = 125.0) {
  SimEpisode run;
  EpisodeOptions options;
  options.agent = agent;
  options.seed = seed;
  options.params.sim.episode_limit_s = limit_s;
  std::string error;
  EXPECT_TRUE(run.setup(scenario(scenario_name), options, &error)) << error;
  EpisodeOutcome out = run.run();
  if (trace) *trace = run.world().trace().robot;
  return out;
}

// The tasks an episode's executive runs, in its order; each stage with its row's spec.
std::vector<Task> registered_tasks(const std::string& agent, bool paced_real_time) {
  SimEpisode run;
  EpisodeOptions options;
  options.agent = agent;
  options.paced_real_time = paced_real_time;
  EXPECT_TRUE(run.setup(scenario("doorway"), options));
  std::vector<Task> tasks;
  const rt::Executive& executive = run.executive();
  for (size_t i = 0; i < executive.stage_count(); ++i) {
    const rt::StageSpec& spec = executive.stage_spec(i);
    size_t t = 0;
    while (t < kTaskCount && std::string(task_spec(static_cast<Task>(t)).name) != spec.name) ++t;
    if (t == kTaskCount) {
      ADD_FAILURE() << spec.name << " is not in the task table";
      continue;
    }
    const rt::StageSpec& row = task_spec(static_cast<Task>(t));
    EXPECT_TRUE(spec.budget_ns == row.budget_ns && spec.divisor == row.divisor && spec.phase == row.phase &&
                spec.overrun == row.overrun && spec.grouped == row.grouped)
        << spec.name;
    tasks.push_back(static_cast<Task>(t));
  }
  return tasks;
}

TEST(TaskTable, EveryStageIsRegisteredFromTheTableInItsOrder) {
  using enum Task;
  const std::vector<Task> perception = {kPerceptionInput, kScan, kWaypoints, kTracking, kForecast, kMapping, kPra};
  // The simulated camera renders in its own stage (the simulator's work, not sense's).
  std::vector<Task> expected = {kSim, kSimCamera, kSense};
  expected.insert(expected.end(), perception.begin(), perception.end());
  expected.push_back(kAgent);
  expected.push_back(kSupervisor);  // the last word on every command
  EXPECT_EQ(registered_tasks("ahead", false), expected);
  EXPECT_EQ(registered_tasks("reactive", true), expected);
  EXPECT_EQ(registered_tasks("route-follower", false),
            (std::vector<Task>{kSim, kSimCamera, kSense, kAgent, kSupervisor}));
}

// Figure 1: a person comes down a corridor too narrow to pass each other in.
TEST(ClosedLoop, AheadWaitsAtTheCorridorThenPassesWithoutCollision) {
  const EpisodeOutcome out = run_agent("corridor_oncoming", "ahead");
  EXPECT_TRUE(out.metrics.success);
  EXPECT_EQ(out.metrics.collisions, 0);
  EXPECT_GT(out.metrics.wait_time_s, 2.0);    // it waited for the person ...
  EXPECT_LT(out.metrics.time_s, 90.0);        // ... and then went through
  EXPECT_GT(out.planner.plans_selected, 1u);  // scripts of the Cerebellum ran
  EXPECT_EQ(out.stage_overruns, 0u);          // lockstep: no stage result was dropped
}

TEST(ClosedLoop, RouteFollowerWithoutRiskCollidesOrDeadlocks) {
  const EpisodeOutcome out = run_agent("corridor_oncoming", "route-follower");
  EXPECT_FALSE(out.metrics.success);
  EXPECT_TRUE(out.metrics.collisions > 0 || out.metrics.timed_out);
}

TEST(ClosedLoop, EveryAgentIsBitIdenticalForASeed) {
  for (const std::string agent : {"ahead", "ahead-serial", "ahead-no-cerebellum", "reactive", "anticipatory"}) {
    std::vector<hal::Pose2D> a, b, c;
    // 30 s of the densest scenario: the crowd, the mapping and planner threads all matter.
    const EpisodeOutcome first = run_agent("dense_lobby", agent, 5, &a, 30.0);
    const EpisodeOutcome again = run_agent("dense_lobby", agent, 5, &b, 30.0);
    run_agent("dense_lobby", agent, 6, &c, 30.0);
    ASSERT_EQ(a.size(), b.size()) << agent;
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(hal::Pose2D)), 0) << agent;
    EXPECT_EQ(first.metrics.NE_m, again.metrics.NE_m) << agent;
    EXPECT_EQ(first.metrics.collisions, again.metrics.collisions) << agent;
    EXPECT_EQ(first.planner.plans_selected, again.planner.plans_selected) << agent;
    EXPECT_EQ(first.planner.reflex_stops, again.planner.reflex_stops) << agent;
    EXPECT_TRUE(a.size() != c.size() || std::memcmp(a.data(), c.data(), a.size() * sizeof(hal::Pose2D)) != 0)
        << agent << ": another seed, another crowd, another run";
  }
}

TEST(ClosedLoop, AheadLoopAllocatesNothingAfterStart) {
  if (!test::allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator";
  EpisodeOptions options;
  options.agent = "ahead";
  const test::EpisodeHeapOps counted = test::count_episode_heap_ops(scenario("doorway"), options);
  EXPECT_GT(counted.counted_ticks, 200);
  EXPECT_EQ(counted.ops.allocations, 0u);
  EXPECT_EQ(counted.ops.frees, 0u);
  EXPECT_GT(counted.outcome.planner.plans_selected, 2u);  // the planner threads worked meanwhile
}

}  // namespace
}  // namespace ahead::firmware
