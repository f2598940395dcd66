#include "perception/stages.hpp"

namespace ahead::perception {

void ScanStage::configure(const hal::CameraSpec& camera, const DepthScanParams& params, int64_t stale_after_ns) {
  for (int buffer = 0; buffer < 2; ++buffer) {  // both buffers, and an empty scan published first
    out_.scans.back().configure(camera, params);
    out_.scans.publish();
  }
  out_.fresh = false;
  out_.stamp_ns = 0;
  out_.usable = true;
  stale_after_ns_ = stale_after_ns;
  candidate_ = Candidate::kNone;
  counters_ = Counters{};
}

void ScanStage::run(const rt::TickInfo&) noexcept {
  out_.fresh = false;
  candidate_ = Candidate::kNone;
  if (in_.frame == nullptr) {
    ++counters_.missing_frames;
    return;
  }
  if (in_.now_ns - in_.frame->stamp_ns > stale_after_ns_) {
    ++counters_.stale_frames;
    return;
  }
  const DepthScanStats stats = out_.scans.back().process(*in_.frame);
  counters_.invalid_pixels += stats.invalid;
  candidate_ = stats.empty ? Candidate::kEmpty : Candidate::kScan;
}

void ScanStage::commit() noexcept {
  switch (candidate_) {
    case Candidate::kNone: break;
    case Candidate::kEmpty:
      // An empty panorama: the last good scan stays, but the reflex must not trust it.
      out_.usable = false;
      ++counters_.empty_frames;
      break;
    case Candidate::kScan:
      out_.scans.publish();
      out_.usable = out_.fresh = true;
      out_.stamp_ns = in_.frame->stamp_ns;
      ++counters_.frames;
      break;
  }
}

void ScanStage::on_overrun(rt::OverrunPolicy) noexcept {
  ++counters_.overruns;  // nothing published: not fresh, the last scan and its stamp stay
  if (candidate_ == Candidate::kEmpty) out_.usable = false;  // late or not, the camera saw nothing
}

void WaypointStage::configure(const WaypointParams& waypoints, const PathParams& paths, const hal::BaseLimits& base) {
  predictors_.fill(WaypointPredictor(waypoints));
  committed_ = 0;
  free_space_.grid = &predictors_[committed_].grid();
  planner_ = LocalPlanner(paths, base);
  paths_ = PathSet{};
  overruns_ = 0;
}

void WaypointStage::run(const rt::TickInfo&) noexcept {
  if (!scan_.fresh) return;  // keep the previous paths (their stamp tells their age)
  predictors_[1 - committed_].predict(scan_.depth(), waypoints_);
  build_path_set(planner_, in_.frame->pose, in_.odometry.linear_mps, in_.frame->stamp_ns, in_.frame->sequence,
                 waypoints_, candidate_);
  for (CandidatePath& path : candidate_.paths)
    measure_lateral_free_space(predictors_[1 - committed_].grid(), in_.frame->pose, path);
}

void WaypointStage::commit() noexcept {
  if (!scan_.fresh) return;
  paths_ = candidate_;
  committed_ = 1 - committed_;
  free_space_.grid = &predictors_[committed_].grid();
}

void TrackingStage::configure(const DetectorParams& detector, const TrackerParams& tracker) {
  detector_ = PeopleDetector(detector);
  tracker_ = candidate_tracker_ = PeopleTracker(tracker);
  detections_.clear();
  tracks_ = TrackSet{};
  overruns_ = 0;
}

void TrackingStage::run(const rt::TickInfo&) noexcept {
  candidate_tracker_ = tracker_;
  if (scan_.fresh) {
    detector_.detect(scan_.depth(), &static_map_.newest(), candidate_detections_);
    candidate_tracker_.update(candidate_detections_, in_.frame->stamp_ns);
  }
  candidate_tracker_.snapshot(in_.now_ns, candidate_tracks_);
}

void TrackingStage::commit() noexcept {
  tracker_ = candidate_tracker_;
  if (scan_.fresh) detections_ = candidate_detections_;
  tracks_ = candidate_tracks_;
}

void ForecastStage::configure(const ForecastParams& params) {
  forecaster_ = SogmForecaster(params);
  out_.reset();
  overruns_ = 0;
}

void ForecastStage::run(const rt::TickInfo&) noexcept {
  forecaster_.forecast(tracks_, &static_map_.newest(), scan_.fresh ? &scan_.depth() : nullptr, in_.odometry.pose,
                       in_.now_ns, out_.back());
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
  if (scan_.fresh) mapping_.maybe_submit(scan_.depth(), in_.now_ns);
}

}  // namespace ahead::perception
