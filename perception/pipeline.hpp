// Perception in the loop: the state of the perception cores and the thin RT stage
// shells the composition root registers with the executive (scan -> waypoints and
// paths -> detection and tracking -> SOGM forecast, and the hand-off to the mapping
// thread). Everything is allocated in configure(); the stages allocate nothing.
//
// Bad input is handled and counted, never fatal: no new frame this tick (previous
// results kept), a stale frame (older than stale_after_ns), an empty panorama (no
// valid pixel), invalid pixels (NaN, no return, out of range).
#pragma once

#include <memory>
#include <string>

#include "hal/types.hpp"
#include "hal/camera.hpp"
#include "perception/depth_scan.hpp"
#include "perception/detector.hpp"
#include "perception/local_path.hpp"
#include "perception/mapping_worker.hpp"
#include "perception/sogm.hpp"
#include "perception/tracker.hpp"
#include "perception/waypoint_predictor.hpp"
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
  uint64_t overruns = 0;        // stage results dropped for running past the budget
};

class Perception {
 public:
  Perception();
  ~Perception();
  void configure(const PerceptionParams& params, const hal::CameraSpec& camera, const hal::BaseLimits& base);
  void start(rt::TimingMode mode);                 // the mapping thread
  bool stop(const std::string& save_map_path = "");  // joins; optionally writes the octree

  // Inputs, set by the sensing stage before the perception stages run: the new frame of
  // this tick (null when none) and the latest odometry.
  void set_inputs(const hal::PanoramaFrame* new_frame, const hal::OdometrySample& odometry, int64_t now_ns) noexcept;

  // The stages, in execution order.
  rt::Stage& scan_stage();
  rt::Stage& waypoint_stage();
  rt::Stage& tracking_stage();
  rt::Stage& forecast_stage();
  rt::Stage& mapping_stage();

  // Outputs (read on the loop thread by later stages).
  bool fresh_this_tick() const { return scan_valid_; }
  const PathSet& paths() const { return paths_; }
  const TrackSet& tracks() const { return tracks_; }
  const Sogm& sogm() const { return *sogm_; }
  const StaticGrid& static_map() const { return *static_map_; }
  const DepthScan& scan() const { return scan_; }
  const LocalGrid& free_space() const { return predictor_.grid(); }  // of the last fresh frame
  const DetectionList& detections() const { return detections_; }
  const PerceptionCounters& counters() const { return counters_; }
  const PerceptionParams& params() const { return params_; }

 private:
  class ScanStage;
  class WaypointStage;
  class TrackingStage;
  class ForecastStage;
  class MappingStage;

  PerceptionParams params_;
  DepthScan scan_;
  WaypointPredictor predictor_;  // holds its free-space grid: ~160 KiB, so Perception lives on the heap
  LocalPlanner planner_;
  PeopleDetector detector_;
  PeopleTracker tracker_;
  SogmForecaster forecaster_;
  MappingWorker mapping_;

  const hal::PanoramaFrame* frame_ = nullptr;
  hal::OdometrySample odometry_;
  int64_t now_ns_ = 0;
  bool scan_valid_ = false;
  rt::FixedVector<Waypoint, kMaxPaths> waypoints_;
  PathSet paths_;
  DetectionList detections_;
  TrackSet tracks_;
  std::unique_ptr<Sogm> sogm_;
  std::unique_ptr<StaticGrid> static_map_;
  std::unique_ptr<StaticGrid> incoming_map_;
  PerceptionCounters counters_;

  std::unique_ptr<ScanStage> scan_stage_;
  std::unique_ptr<WaypointStage> waypoint_stage_;
  std::unique_ptr<TrackingStage> tracking_stage_;
  std::unique_ptr<ForecastStage> forecast_stage_;
  std::unique_ptr<MappingStage> mapping_stage_;
};

}  // namespace ahead::perception
