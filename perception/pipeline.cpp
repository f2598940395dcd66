#include "perception/pipeline.hpp"

namespace ahead::perception {

Perception::Perception() = default;
Perception::~Perception() { stop(); }

void Perception::configure(const PerceptionParams& params, const hal::CameraSpec& camera, const hal::BaseLimits& base) {
  params_ = params;
  params_.mapping.camera_height_m = camera.camera_height_m;
  input_ = FrameInput{};
  scan_stage_.configure(camera, params.scan, params.stale_after_ns);
  waypoint_stage_.configure(params.waypoints, params.paths, base);
  tracking_stage_.configure(params.detector, params.tracker);
  forecast_stage_.configure(params.forecast);
  mapping_stage_.configure();
}

void Perception::start(rt::TimingMode mode) { mapping_stage_.start(params_.mapping, mode); }
bool Perception::stop(const std::string& save_map_path) { return mapping_stage_.stop(save_map_path); }

PerceptionCounters Perception::counters() const {
  const ScanStage::Counters& scan = scan_stage_.counters();
  PerceptionCounters c;
  c.frames = scan.frames;
  c.missing_frames = scan.missing_frames;
  c.stale_frames = scan.stale_frames;
  c.empty_frames = scan.empty_frames;
  c.invalid_pixels = scan.invalid_pixels;
  c.map_updates = mapping_stage_.map_updates();
  c.overruns = scan.overruns + waypoint_stage_.overruns() + tracking_stage_.overruns() + forecast_stage_.overruns();
  return c;
}

}  // namespace ahead::perception
