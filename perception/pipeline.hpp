// Perception in the loop: its stages (perception/stages.hpp), wired here to the
// hand-offs they read and write (perception/handoff.hpp): scan -> waypoints and paths ->
// detection and tracking -> SOGM forecast, and the hand-off to the mapping thread.
// Everything is allocated in configure(); the stages allocate nothing.
//
// Bad input is handled and counted, never fatal: no new frame this tick (previous
// results kept), a stale frame (older than stale_after_ns), an empty panorama (no
// valid pixel), invalid pixels (NaN, no return, out of range).
#pragma once

#include <memory>
#include <string>

#include "hal/camera.hpp"
#include "hal/types.hpp"
#include "perception/handoff.hpp"
#include "perception/stages.hpp"
#include "rt/executive.hpp"

namespace ahead::perception {

struct PerceptionParams {
  DepthScanParams scan;
  WaypointParams waypoints;
  PathParams paths;
  DetectorParams detector;
  TrackerParams tracker;
  ForecastParams forecast;
  MappingParams mapping;
  int64_t stale_after_ns = 100'000'000;  // 2 loop periods
};

struct PerceptionCounters {
  uint64_t frames = 0;          // frames processed
  uint64_t missing_frames = 0;  // perception ticks without a new frame
  uint64_t stale_frames = 0;
  uint64_t empty_frames = 0;
  uint64_t invalid_pixels = 0;
  uint64_t map_updates = 0;
  uint64_t overruns = 0;  // stage results dropped for running past the budget
};

class Perception {
 public:
  Perception();
  ~Perception();
  void configure(const PerceptionParams& params, const hal::CameraSpec& camera, const hal::BaseLimits& base);
  void start(rt::TimingMode mode);                   // the mapping thread
  bool stop(const std::string& save_map_path = "");  // joins; optionally writes the octree

  // The input the perception_input stage writes each tick, before the stages run.
  FrameInput& input() { return input_; }
  // The stages, in execution order.
  rt::Stage& scan_stage() { return scan_stage_; }
  rt::Stage& waypoint_stage() { return waypoint_stage_; }
  rt::Stage& tracking_stage() { return tracking_stage_; }
  rt::Stage& forecast_stage() { return forecast_stage_; }
  rt::Stage& mapping_stage() { return mapping_stage_; }
  // The mapping thread (health, fault injection).
  MappingWorker& mapping_worker() { return mapping_stage_.worker(); }
  const MappingWorker& mapping_worker() const { return mapping_stage_.worker(); }
  // What the PRA and the agents read.
  PerceptionOutputs outputs() const { return {scan_, paths_, free_space_, detections_, tracks_, sogm_}; }

  // The same, one by one (tests, tools).
  bool fresh_this_tick() const { return scan_.fresh; }
  const PathSet& paths() const { return paths_; }
  const TrackSet& tracks() const { return tracks_; }
  const Sogm& sogm() const { return sogm_.newest(); }
  const StaticGrid& static_map() const { return static_map_.newest(); }
  const DepthScan& scan() const { return scan_.depth(); }
  const LocalGrid& free_space() const { return *free_space_.grid; }
  const DetectionList& detections() const { return detections_; }
  PerceptionCounters counters() const;
  const PerceptionParams& params() const { return params_; }

 private:
  PerceptionParams params_;
  // The hand-offs, each with its writer.
  FrameInput input_;            // perception_input (the composition root)
  ScanOutput scan_;             // scan
  PathSet paths_;               // waypoints
  FreeSpaceOutput free_space_;  // waypoints
  DetectionList detections_;    // tracking
  TrackSet tracks_;             // tracking
  SogmOutput sogm_;             // forecast
  StaticMapOutput static_map_;  // mapping
  // The stages, wired: what each reads -> what it writes.
  ScanStage scan_stage_{input_, /* -> */ scan_};
  WaypointStage waypoint_stage_{input_, scan_, /* -> */ paths_, free_space_};
  TrackingStage tracking_stage_{input_, scan_, static_map_, /* -> */ detections_, tracks_};
  ForecastStage forecast_stage_{input_, scan_, static_map_, tracks_, /* -> */ sogm_};
  MappingStage mapping_stage_{input_, scan_, /* -> */ static_map_};
};

}  // namespace ahead::perception
