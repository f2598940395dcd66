// Perception in the closed loop over simulated episodes: tracks against the true
// people, no allocation on the loop thread, bad frames handled and counted,
// determinism with the mapping thread, late stages' results dropped or the previous kept.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <memory>

#include "firmware_like/sim_episode.hpp"
#include "firmware_like/task_table.hpp"
#include "perception/pipeline.hpp"
#include "tests/perception/perception_test_scenes.hpp"
#include "tests/support/alloc_counter.hpp"
#include "tests/support/builtin_scenario.hpp"

namespace ahead::perception {
namespace {

sim::Episode scenario(const std::string& name) { return test::builtin_scenario(name); }

firmware::EpisodeOptions with_perception(uint64_t seed = 1) {
  firmware::EpisodeOptions o;
  o.seed = seed;
  o.perception = true;
  return o;
}

// People the robot can see: within 4 m with a clear line of sight past the walls.
bool visible(const sim::WorldMap& map, const hal::Pose2D& robot, const hal::Point2& p) {
  const hal::Point2 origin{robot.x_m, robot.y_m}, d = p - origin;
  if (norm(d) > 4.0 || norm(d) < 0.4) return false;
  return map.raycast(origin, normalized(d), norm(d)).hit == false;
}

TEST(PerceptionLoop, TracksFollowThePeopleInSimulatedEpisodes) {
  for (const char* name : {"circle_crossing", "crossing_flow", "doorway", "standing_group"}) {
    firmware::SimEpisode run;
    ASSERT_TRUE(run.setup(scenario(name), with_perception()));
    ASSERT_TRUE(run.start());
    uint64_t tracks = 0, true_tracks = 0, visible_people = 0, found_people = 0;
    for (int tick = 0; run.step(); ++tick) {
      if (tick % 10 != 3 || tick < 20) continue;
      const auto& world = run.world();
      const TrackSet& ts = run.perception()->tracks();
      for (const Track& t : ts.tracks) {
        ++tracks;
        for (const sim::PersonState& p : world.people()) {
          if (std::hypot(p.position_m.x_m - t.position.x_m, p.position_m.y_m - t.position.y_m) < 0.5) {
            ++true_tracks;
            break;
          }
        }
      }
      for (const sim::PersonState& p : world.people()) {
        if (!visible(world.map(), world.robot_pose(), p.position_m)) continue;
        ++visible_people;
        for (const Track& t : ts.tracks) {
          if (std::hypot(p.position_m.x_m - t.position.x_m, p.position_m.y_m - t.position.y_m) < 0.5) {
            ++found_people;
            break;
          }
        }
      }
    }
    run.finish();
    ASSERT_GT(tracks, 0u) << name;
    const double precision = static_cast<double>(true_tracks) / tracks;
    const double recall = static_cast<double>(found_people) / visible_people;
    EXPECT_GT(precision, 0.8) << name;  // measured 0.85-1.0 (doorway lowest: people pass close to the door frame)
    EXPECT_GT(recall, 0.7) << name;
    RecordProperty(std::string(name) + "_precision", std::to_string(precision));
    RecordProperty(std::string(name) + "_recall", std::to_string(recall));
  }
}

TEST(PerceptionLoop, PathsAndForecastAreProducedEveryCameraFrame) {
  firmware::SimEpisode run;
  ASSERT_TRUE(run.setup(scenario("corridor_oncoming"), with_perception()));
  const firmware::EpisodeOutcome out = run.run();
  const PerceptionCounters& c = out.perception;
  EXPECT_GT(c.frames, 1000u);  // 10 Hz over the 125 s the route follower stays stuck
  EXPECT_EQ(c.stale_frames, 0u);
  EXPECT_EQ(c.empty_frames, 0u);
  EXPECT_LE(c.missing_frames, 1u);
  EXPECT_GT(c.map_updates, 100u);  // about 2 Hz
  EXPECT_FALSE(run.perception()->paths().paths.empty());
}

TEST(PerceptionLoop, LoopThreadAllocatesNothingAfterStart) {
  if (!test::allocation_counting_supported()) GTEST_SKIP() << "allocation counting needs the plain allocator";
  firmware::SimEpisode run;
  ASSERT_TRUE(run.setup(scenario("dense_lobby"), with_perception()));
  ASSERT_TRUE(run.start());
  for (int i = 0; i < 20; ++i) run.step();  // warm-up
  test::start_counting_heap_ops();
  int ticks = 0;
  while (run.step()) ++ticks;
  const test::HeapOps ops = test::stop_counting_heap_ops();
  run.finish();
  EXPECT_GT(ticks, 300);
  EXPECT_EQ(ops.allocations, 0u);
  EXPECT_EQ(ops.frees, 0u);
  EXPECT_GT(run.perception()->counters().map_updates, 10u);  // the mapping thread did work meanwhile
}

TEST(PerceptionLoop, SameSeedSameTracksWithTheMappingThread) {
  auto run_once = [](uint64_t seed) {
    firmware::SimEpisode run;
    EXPECT_TRUE(run.setup(scenario("crossing_flow"), with_perception(seed)));
    run.run();
    return std::make_pair(run.perception()->tracks(), run.world().robot_pose());
  };
  const auto a = run_once(7), b = run_once(7);
  ASSERT_EQ(a.first.tracks.size(), b.first.tracks.size());
  for (size_t i = 0; i < a.first.tracks.size(); ++i) {
    EXPECT_EQ(std::memcmp(&a.first.tracks[i], &b.first.tracks[i], sizeof(Track)), 0) << i;
  }
  EXPECT_EQ(std::memcmp(&a.second, &b.second, sizeof(hal::Pose2D)), 0);
}

// Bad frames fed straight to the pipeline.
class PerceptionInput : public ::testing::Test {
 protected:
  void SetUp() override {
    map_ = sim::testing::room(8, 6);
    frame_ = testing::render(*map_, {testing::person_at(5.0, 3.0)}, {2.0, 3.0, 0.0}, 1'000'000'000);
    p_.configure({}, frame_.spec, {});
    p_.start(rt::TimingMode::kLockstep);
  }
  void TearDown() override { p_.stop(); }
  void tick(const hal::PanoramaFrame* frame, int64_t now_ns) {
    hal::OdometrySample odom;
    odom.pose = frame_.pose;
    p_.input() = {frame, odom, now_ns};
    const rt::TickInfo info{};
    for (rt::Stage* s :
         {&p_.scan_stage(), &p_.waypoint_stage(), &p_.tracking_stage(), &p_.forecast_stage(), &p_.mapping_stage()}) {
      s->run(info);
      s->commit();
    }
  }
  std::shared_ptr<sim::WorldMap> map_;
  hal::PanoramaFrame frame_;
  Perception p_;
};

TEST_F(PerceptionInput, GoodFrameThenMissingStaleAndEmptyOnesKeepThePreviousPaths) {
  tick(&frame_, 1'000'000'000);
  ASSERT_TRUE(p_.fresh_this_tick());
  const size_t paths = p_.paths().paths.size();
  ASSERT_GT(paths, 0u);
  const int64_t stamp = p_.paths().stamp_ns;

  tick(nullptr, 1'100'000'000);
  EXPECT_EQ(p_.counters().missing_frames, 1u);
  tick(&frame_, 1'150'000'000);  // 150 ms old: older than 2 periods
  EXPECT_EQ(p_.counters().stale_frames, 1u);
  hal::PanoramaFrame empty = frame_;
  for (auto& d : empty.depth_m) d = cv::Mat(64, 64, CV_32FC1, cv::Scalar(std::nanf("")));
  empty.stamp_ns = 1'200'000'000;
  tick(&empty, 1'200'000'000);
  EXPECT_EQ(p_.counters().empty_frames, 1u);
  EXPECT_EQ(p_.counters().invalid_pixels, 12u * 64 * 64);
  EXPECT_FALSE(p_.fresh_this_tick());
  EXPECT_EQ(p_.paths().paths.size(), paths);  // kept, and their stamp says how old
  EXPECT_EQ(p_.paths().stamp_ns, stamp);
  EXPECT_EQ(p_.counters().frames, 1u);
}

TEST_F(PerceptionInput, PartlyBrokenFrameStillWorks) {
  hal::PanoramaFrame broken = frame_;
  for (int v = 0; v < 12; v += 3) broken.depth_m[static_cast<size_t>(v)] = cv::Mat(64, 64, CV_32FC1, cv::Scalar(0.0f));
  tick(&broken, 1'000'000'000);
  EXPECT_TRUE(p_.fresh_this_tick());
  EXPECT_EQ(p_.counters().invalid_pixels, 4u * 64 * 64);
  EXPECT_GT(p_.paths().paths.size(), 0u);
}

// A stage that runs the real one and then, on the ticks asked for, spends simulated time
// past its budget: the executive must not use that tick's result.
class SlowStage final : public rt::Stage {
 public:
  SlowStage(rt::Stage& inner, rt::SimulatedClock& clock, int64_t late_by_ns)
      : inner_(inner), clock_(clock), late_by_ns_(late_by_ns) {}
  void run(const rt::TickInfo& tick) noexcept override {
    inner_.run(tick);
    if (slow_next) clock_.advance_ns(late_by_ns_);
    slow_next = false;
  }
  void commit() noexcept override { inner_.commit(); }
  void on_overrun(rt::OverrunPolicy policy) noexcept override { inner_.on_overrun(policy); }
  bool slow_next = false;

 private:
  rt::Stage& inner_;
  rt::SimulatedClock& clock_;
  int64_t late_by_ns_;
};

// The perception stages on the executive with the task table's budgets and overrun
// policies (every tick: divisor 1), one of them slow on demand.
class LatePerceptionStage : public PerceptionInput {
 protected:
  static constexpr int64_t kPeriod = 100'000'000;
  void start_loop(firmware::Task slow_task) {
    ASSERT_TRUE(exec_.configure({.period_ns = kPeriod}));
    const std::pair<firmware::Task, rt::Stage*> stages[] = {{firmware::Task::kScan, &p_.scan_stage()},
                                                            {firmware::Task::kWaypoints, &p_.waypoint_stage()},
                                                            {firmware::Task::kTracking, &p_.tracking_stage()},
                                                            {firmware::Task::kForecast, &p_.forecast_stage()},
                                                            {firmware::Task::kMapping, &p_.mapping_stage()}};
    for (const auto& [task, stage] : stages) {
      rt::StageSpec spec = firmware::task_spec(task);
      spec.divisor = 1;
      spec.phase = 0;
      if (task == slow_task) {
        slow_ = std::make_unique<SlowStage>(*stage, clock_, spec.budget_ns + 1);
        ASSERT_TRUE(exec_.add_stage(spec, *slow_));
      } else {
        ASSERT_TRUE(exec_.add_stage(spec, *stage));
      }
    }
    ASSERT_TRUE(exec_.activate());
  }
  // One tick on a frame of the person at x (null: no frame), released at the next period.
  void step(double person_x, bool slow) {
    const int64_t now = exec_.next_release_ns();
    frames_.push_back(testing::render(*map_, {testing::person_at(person_x, 3.0)}, {2.0, 3.0, 0.0}, now));
    frames_.back().sequence = frames_.size();
    hal::OdometrySample odom;
    odom.pose = frames_.back().pose;
    odom.stamp_ns = now;
    p_.input() = {&frames_.back(), odom, now};
    slow_->slow_next = slow;
    ASSERT_TRUE(exec_.step());
  }
  rt::SimulatedClock clock_{kPeriod};
  rt::Executive exec_{clock_};
  std::unique_ptr<SlowStage> slow_;
  std::deque<hal::PanoramaFrame> frames_;  // stable addresses: the input points at one
};

TEST_F(LatePerceptionStage, ALateScanIsDroppedAndTheLastGoodOneStays) {
  start_loop(firmware::Task::kScan);
  step(5.0, false);
  ASSERT_TRUE(p_.fresh_this_tick());
  const DepthScan* scan = &p_.scan();
  const int64_t stamp = p_.outputs().scan.stamp_ns;
  const PathSet paths = p_.paths();
  step(4.0, true);
  EXPECT_FALSE(p_.fresh_this_tick());
  EXPECT_EQ(&p_.scan(), scan);  // the published buffer was not swapped ...
  EXPECT_EQ(p_.outputs().scan.stamp_ns, stamp);
  EXPECT_EQ(p_.paths().stamp_ns, paths.stamp_ns);  // ... so the later stages kept theirs
  EXPECT_EQ(p_.counters().overruns, 1u);
  EXPECT_EQ(exec_.stage_stats(0).overruns, 1u);
  step(4.0, false);  // on time again: the new scan is used
  EXPECT_TRUE(p_.fresh_this_tick());
  EXPECT_NE(&p_.scan(), scan);
  EXPECT_GT(p_.outputs().scan.stamp_ns, stamp);
}

TEST_F(LatePerceptionStage, ALateForecastKeepsThePreviousSogm) {
  start_loop(firmware::Task::kForecast);
  step(5.0, false);
  const auto before = std::make_unique<Sogm>(p_.sogm());
  step(4.0, true);
  EXPECT_TRUE(p_.fresh_this_tick());                                  // the scan, paths and tracks moved on ...
  EXPECT_EQ(std::memcmp(&p_.sogm(), before.get(), sizeof(Sogm)), 0);  // ... the forecast did not
  step(4.0, false);
  EXPECT_NE(std::memcmp(&p_.sogm(), before.get(), sizeof(Sogm)), 0);
  EXPECT_GT(p_.sogm().stamp_ns, before->stamp_ns);
}

TEST_F(LatePerceptionStage, ALateTrackingUpdateKeepsTracksAndDetections) {
  start_loop(firmware::Task::kTracking);
  for (int i = 0; i < 4; ++i) step(5.0 - 0.1 * i, false);  // a confirmed track
  ASSERT_FALSE(p_.tracks().tracks.empty());
  const TrackSet tracks = p_.tracks();
  const DetectionList detections = p_.detections();
  step(4.0, true);
  ASSERT_EQ(p_.tracks().tracks.size(), tracks.tracks.size());
  EXPECT_EQ(p_.tracks().tracks[0].position.x_m, tracks.tracks[0].position.x_m);
  EXPECT_EQ(p_.tracks().tracks[0].velocity_mps.x_m, tracks.tracks[0].velocity_mps.x_m);
  EXPECT_EQ(p_.tracks().tracks[0].last_update_ns, tracks.tracks[0].last_update_ns);
  EXPECT_EQ(p_.tracks().stamp_ns, tracks.stamp_ns);
  ASSERT_EQ(p_.detections().size(), detections.size());
  for (size_t i = 0; i < detections.size(); ++i) {  // the late ones (at 4.0 m) were not published
    EXPECT_EQ(p_.detections()[i].position.x_m, detections[i].position.x_m) << i;
    EXPECT_EQ(p_.detections()[i].position.y_m, detections[i].position.y_m) << i;
  }
  step(4.0, false);  // on time: the person's jump to 4.0 m reaches the tracks
  ASSERT_FALSE(p_.tracks().tracks.empty());
  EXPECT_GT(p_.tracks().stamp_ns, tracks.stamp_ns);
  EXPECT_LT(p_.tracks().tracks[0].position.x_m, tracks.tracks[0].position.x_m);
}

TEST_F(LatePerceptionStage, LateWaypointsKeepThePreviousPathsAndFreeSpace) {
  start_loop(firmware::Task::kWaypoints);
  step(5.0, false);
  ASSERT_FALSE(p_.paths().paths.empty());
  const int64_t stamp = p_.paths().stamp_ns;
  const LocalGrid* grid = &p_.free_space();
  step(4.0, true);
  EXPECT_EQ(p_.paths().stamp_ns, stamp);
  EXPECT_EQ(&p_.free_space(), grid);
  step(4.0, false);
  EXPECT_GT(p_.paths().stamp_ns, stamp);
  EXPECT_NE(&p_.free_space(), grid);
}

}  // namespace
}  // namespace ahead::perception
