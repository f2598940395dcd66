#include "perception/stages.hpp"

namespace ahead::perception {

void ScanStage::configure(const hal::CameraSpec& camera, const DepthScanParams& params, int64_t stale_after_ns) {
  out_.depth.configure(camera, params);
  out_.fresh = false;
  out_.stamp_ns = previous_stamp_ns_ = 0;
  out_.usable = true;
  stale_after_ns_ = stale_after_ns;
  counters_ = Counters{};
}

void ScanStage::run(const rt::TickInfo&) noexcept {
  out_.fresh = false;
  if (in_.frame == nullptr) {
    ++counters_.missing_frames;
    return;
  }
  if (in_.now_ns - in_.frame->stamp_ns > stale_after_ns_) {
    ++counters_.stale_frames;
    return;
  }
  const DepthScanStats stats = out_.depth.process(*in_.frame);
  counters_.invalid_pixels += stats.invalid;
  out_.usable = !stats.empty;  // an empty scan replaced the last good one: the reflex must not trust it
  if (stats.empty) {
    ++counters_.empty_frames;
    return;
  }
  ++counters_.frames;
  out_.fresh = true;
  previous_stamp_ns_ = out_.stamp_ns;
  out_.stamp_ns = in_.frame->stamp_ns;
}

void ScanStage::on_overrun(rt::OverrunPolicy) noexcept {
  if (out_.fresh) out_.stamp_ns = previous_stamp_ns_;  // not used: its age is the last one's
  out_.fresh = false;                                  // a late scan is not used this tick
  ++counters_.overruns;
}

void WaypointStage::configure(const WaypointParams& waypoints, const PathParams& paths, const hal::BaseLimits& base) {
  predictor_ = WaypointPredictor(waypoints);
  planner_ = LocalPlanner(paths, base);
  out_ = PathSet{};
  overruns_ = 0;
}

void WaypointStage::run(const rt::TickInfo&) noexcept {
  if (!scan_.fresh) return;  // keep the previous paths (their stamp tells their age)
  predictor_.predict(scan_.depth, waypoints_);
  build_path_set(planner_, in_.frame->pose, in_.odometry.linear_mps, in_.frame->stamp_ns, in_.frame->sequence,
                 waypoints_, candidate_);
}

void WaypointStage::commit() noexcept {
  if (scan_.fresh) out_ = candidate_;
}

void TrackingStage::configure(const DetectorParams& detector, const TrackerParams& tracker) {
  detector_ = PeopleDetector(detector);
  tracker_ = PeopleTracker(tracker);
  detections_.clear();
  tracks_ = TrackSet{};
  overruns_ = 0;
}

void TrackingStage::run(const rt::TickInfo&) noexcept {
  if (scan_.fresh) {
    detector_.detect(scan_.depth, &static_map_.newest(), detections_);
    tracker_.update(detections_, in_.frame->stamp_ns);
  }
  tracker_.snapshot(in_.now_ns, tracks_);
}

void ForecastStage::configure(const ForecastParams& params) {
  forecaster_ = SogmForecaster(params);
  out_ = Sogm{};
  overruns_ = 0;
}

void ForecastStage::run(const rt::TickInfo&) noexcept {
  forecaster_.forecast(tracks_, &static_map_.newest(), scan_.fresh ? &scan_.depth : nullptr, in_.odometry.pose,
                       in_.now_ns, out_);
}

void MappingStage::configure() {
  out_.reset();
  map_updates_ = 0;
}

void MappingStage::run(const rt::TickInfo&) noexcept {
  if (mapping_.poll(in_.now_ns, out_.back())) {
    out_.publish();  // pointer swap: no copy on the loop
    ++map_updates_;
  }
  if (scan_.fresh) mapping_.maybe_submit(scan_.depth, in_.now_ns);
}

}  // namespace ahead::perception
