// The perception stages: thin RT shells around the pure cores, in execution order. Each
// constructor takes what the stage reads (const) and then what it writes (the hand-offs
// of perception/handoff.hpp); a stage owns its cores and its scratch. configure() is
// set-up time (allocates); run() and commit() allocate nothing.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "hal/types.hpp"
#include "perception/handoff.hpp"
#include "perception/local_path.hpp"
#include "perception/mapping_worker.hpp"
#include "perception/tracker.hpp"
#include "perception/waypoint_predictor.hpp"
#include "rt/executive.hpp"

namespace ahead::perception {

// The depth scan of this tick's frame, unless there is none or it is stale or empty
// (counted; out.fresh is false then). It is computed into the output's back buffer and
// published in commit(): a late scan is dropped (the last good one stays, not fresh).
class ScanStage final : public rt::Stage {
 public:
  struct Counters {
    uint64_t frames = 0;          // frames processed
    uint64_t missing_frames = 0;  // perception ticks without a new frame
    uint64_t stale_frames = 0;
    uint64_t empty_frames = 0;
    uint64_t invalid_pixels = 0;
    uint64_t overruns = 0;
  };

  ScanStage(const FrameInput& in, ScanOutput& out) : in_(in), out_(out) {}
  void configure(const hal::CameraSpec& camera, const DepthScanParams& params, int64_t stale_after_ns);
  void run(const rt::TickInfo& tick) noexcept override;
  void commit() noexcept override;
  void on_overrun(rt::OverrunPolicy policy) noexcept override;
  const Counters& counters() const { return counters_; }

 private:
  enum class Candidate : uint8_t { kNone, kScan, kEmpty };
  const FrameInput& in_;
  ScanOutput& out_;
  int64_t stale_after_ns_ = 0;
  Candidate candidate_ = Candidate::kNone;  // what run() left in out_.scans.back()
  Counters counters_;
};

// Waypoints and their local paths from a fresh scan; without one the previous paths are
// kept (their stamp tells their age). The predictor's free-space grid is the stage's
// second output. Two predictors (each holds its grid, ~160 KiB) take turns: run() fills
// the one not committed, commit() publishes its paths and grid; a late result is not
// used (the previous paths and grid stay).
class WaypointStage final : public rt::Stage {
 public:
  WaypointStage(const FrameInput& in, const ScanOutput& scan, PathSet& paths, FreeSpaceOutput& free_space)
      : in_(in), scan_(scan), paths_(paths), free_space_(free_space) {}
  void configure(const WaypointParams& waypoints, const PathParams& paths, const hal::BaseLimits& base);
  void run(const rt::TickInfo& tick) noexcept override;
  void commit() noexcept override;
  void on_overrun(rt::OverrunPolicy) noexcept override { ++overruns_; }
  uint64_t overruns() const { return overruns_; }

 private:
  const FrameInput& in_;
  const ScanOutput& scan_;
  PathSet& paths_;
  FreeSpaceOutput& free_space_;
  std::array<WaypointPredictor, 2> predictors_;
  size_t committed_ = 0;  // the predictor whose grid free_space_ shows
  LocalPlanner planner_;
  rt::FixedVector<Waypoint, kMaxPaths> waypoints_;
  PathSet candidate_;
  uint64_t overruns_ = 0;
};

// People detected in a fresh scan (what the static map does not explain) and the tracks
// updated with them; the tracks are predicted to now every perception tick. run() works
// on a copy of the tracker (fixed-capacity, a few KiB); commit() keeps it and publishes
// the detections and tracks, so a late update leaves tracker, detections and tracks as
// they were.
class TrackingStage final : public rt::Stage {
 public:
  TrackingStage(const FrameInput& in, const ScanOutput& scan, const StaticMapOutput& static_map,
                DetectionList& detections, TrackSet& tracks)
      : in_(in), scan_(scan), static_map_(static_map), detections_(detections), tracks_(tracks) {}
  void configure(const DetectorParams& detector, const TrackerParams& tracker);
  void run(const rt::TickInfo& tick) noexcept override;
  void commit() noexcept override;
  void on_overrun(rt::OverrunPolicy) noexcept override { ++overruns_; }
  uint64_t overruns() const { return overruns_; }

 private:
  const FrameInput& in_;
  const ScanOutput& scan_;
  const StaticMapOutput& static_map_;
  DetectionList& detections_;
  TrackSet& tracks_;
  PeopleDetector detector_;
  PeopleTracker tracker_;
  PeopleTracker candidate_tracker_;
  DetectionList candidate_detections_;
  TrackSet candidate_tracks_;
  uint64_t overruns_ = 0;
};

// The SOGM forecast around the robot from the tracks, the static map and (while the map
// is empty) the fresh scan's structure, into the output's back buffer; commit() swaps it
// in, a late forecast is not used (the previous one stays).
class ForecastStage final : public rt::Stage {
 public:
  ForecastStage(const FrameInput& in, const ScanOutput& scan, const StaticMapOutput& static_map, const TrackSet& tracks,
                SogmOutput& out)
      : in_(in), scan_(scan), static_map_(static_map), tracks_(tracks), out_(out) {}
  void configure(const ForecastParams& params);
  void run(const rt::TickInfo& tick) noexcept override;
  void commit() noexcept override { out_.publish(); }
  void on_overrun(rt::OverrunPolicy) noexcept override { ++overruns_; }
  uint64_t overruns() const { return overruns_; }

 private:
  const FrameInput& in_;
  const ScanOutput& scan_;
  const StaticMapOutput& static_map_;
  const TrackSet& tracks_;
  SogmOutput& out_;
  SogmForecaster forecaster_;
  uint64_t overruns_ = 0;
};

// The hand-off with the mapping thread: publishes its newest grid (a pointer swap) and
// hands it fresh scans.
class MappingStage final : public rt::Stage {
 public:
  MappingStage(const FrameInput& in, const ScanOutput& scan, StaticMapOutput& out) : in_(in), scan_(scan), out_(out) {}
  void configure();
  void start(const MappingParams& params, rt::TimingMode mode) { mapping_.start(params, mode); }
  bool stop(const std::string& save_map_path) { return mapping_.stop(save_map_path); }
  void run(const rt::TickInfo& tick) noexcept override;
  uint64_t map_updates() const { return map_updates_; }
  MappingWorker& worker() { return mapping_; }
  const MappingWorker& worker() const { return mapping_; }

 private:
  const FrameInput& in_;
  const ScanOutput& scan_;
  StaticMapOutput& out_;
  MappingWorker mapping_;
  uint64_t map_updates_ = 0;
};

}  // namespace ahead::perception
