#include "perception/pipeline.hpp"

namespace ahead::perception {

class Perception::ScanStage final : public rt::Stage {
 public:
  explicit ScanStage(Perception& p) : p_(p) {}
  void run(const rt::TickInfo&) noexcept override {
    p_.scan_valid_ = false;
    if (p_.frame_ == nullptr) {
      ++p_.counters_.missing_frames;
      return;
    }
    if (p_.now_ns_ - p_.frame_->stamp_ns > p_.params_.stale_after_ns) {
      ++p_.counters_.stale_frames;
      return;
    }
    const DepthScanStats stats = p_.scan_.process(*p_.frame_);
    p_.counters_.invalid_pixels += stats.invalid;
    if (stats.empty) {
      ++p_.counters_.empty_frames;
      return;
    }
    ++p_.counters_.frames;
    p_.scan_valid_ = true;
  }
  void on_overrun(rt::OverrunPolicy) noexcept override {
    p_.scan_valid_ = false;  // a late scan is not used this tick
    ++p_.counters_.overruns;
  }

 private:
  Perception& p_;
};

class Perception::WaypointStage final : public rt::Stage {
 public:
  explicit WaypointStage(Perception& p) : p_(p) {}
  void run(const rt::TickInfo&) noexcept override {
    if (!p_.scan_valid_) return;  // keep the previous paths (their stamp tells their age)
    p_.predictor_.predict(p_.scan_, p_.waypoints_);
    build_path_set(p_.planner_, p_.frame_->pose, p_.odometry_.linear_mps, p_.frame_->stamp_ns, p_.frame_->sequence,
                   p_.waypoints_, candidate_);
  }
  void commit() noexcept override {
    if (p_.scan_valid_) p_.paths_ = candidate_;
  }
  void on_overrun(rt::OverrunPolicy) noexcept override { ++p_.counters_.overruns; }

 private:
  Perception& p_;
  PathSet candidate_;
};

class Perception::TrackingStage final : public rt::Stage {
 public:
  explicit TrackingStage(Perception& p) : p_(p) {}
  void run(const rt::TickInfo&) noexcept override {
    if (p_.scan_valid_) {
      p_.detector_.detect(p_.scan_, p_.static_map_.get(), p_.detections_);
      p_.tracker_.update(p_.detections_, p_.frame_->stamp_ns);
    }
    p_.tracker_.snapshot(p_.now_ns_, p_.tracks_);
  }
  void on_overrun(rt::OverrunPolicy) noexcept override { ++p_.counters_.overruns; }

 private:
  Perception& p_;
};

class Perception::ForecastStage final : public rt::Stage {
 public:
  explicit ForecastStage(Perception& p) : p_(p) {}
  void run(const rt::TickInfo&) noexcept override {
    p_.forecaster_.forecast(p_.tracks_, p_.static_map_.get(), p_.scan_valid_ ? &p_.scan_ : nullptr, p_.odometry_.pose,
                            p_.now_ns_, *p_.sogm_);
  }
  void on_overrun(rt::OverrunPolicy) noexcept override { ++p_.counters_.overruns; }

 private:
  Perception& p_;
};

class Perception::MappingStage final : public rt::Stage {
 public:
  explicit MappingStage(Perception& p) : p_(p) {}
  void run(const rt::TickInfo&) noexcept override {
    if (p_.mapping_.poll(p_.now_ns_, *p_.incoming_map_)) {
      std::swap(p_.static_map_, p_.incoming_map_);  // pointer swap: no copy on the loop
      ++p_.counters_.map_updates;
    }
    if (p_.scan_valid_) p_.mapping_.maybe_submit(p_.scan_, p_.now_ns_);
  }

 private:
  Perception& p_;
};

Perception::Perception()
    : sogm_(std::make_unique<Sogm>()),
      static_map_(std::make_unique<StaticGrid>()),
      incoming_map_(std::make_unique<StaticGrid>()),
      scan_stage_(std::make_unique<ScanStage>(*this)),
      waypoint_stage_(std::make_unique<WaypointStage>(*this)),
      tracking_stage_(std::make_unique<TrackingStage>(*this)),
      forecast_stage_(std::make_unique<ForecastStage>(*this)),
      mapping_stage_(std::make_unique<MappingStage>(*this)) {}

Perception::~Perception() { stop(); }

void Perception::configure(const PerceptionParams& params, const hal::CameraSpec& camera, const hal::BaseLimits& base) {
  params_ = params;
  scan_.configure(camera, params.scan);
  predictor_ = WaypointPredictor(params.waypoints);
  planner_ = LocalPlanner(params.paths, base);
  detector_ = PeopleDetector(params.detector);
  tracker_ = PeopleTracker(params.tracker);
  forecaster_ = SogmForecaster(params.forecast);
  params_.mapping.camera_height_m = camera.camera_height_m;
  *sogm_ = Sogm{};
  *static_map_ = StaticGrid{};
  *incoming_map_ = StaticGrid{};
  paths_ = PathSet{};
  tracks_ = TrackSet{};
  counters_ = PerceptionCounters{};
  frame_ = nullptr;
  scan_valid_ = false;
}

void Perception::start(rt::TimingMode mode) { mapping_.start(params_.mapping, mode); }
bool Perception::stop(const std::string& save_map_path) { return mapping_.stop(save_map_path); }

void Perception::set_inputs(const hal::PanoramaFrame* new_frame, const hal::OdometrySample& odometry,
                            int64_t now_ns) noexcept {
  frame_ = new_frame;
  odometry_ = odometry;
  now_ns_ = now_ns;
}

rt::Stage& Perception::scan_stage() { return *scan_stage_; }
rt::Stage& Perception::waypoint_stage() { return *waypoint_stage_; }
rt::Stage& Perception::tracking_stage() { return *tracking_stage_; }
rt::Stage& Perception::forecast_stage() { return *forecast_stage_; }
rt::Stage& Perception::mapping_stage() { return *mapping_stage_; }

}  // namespace ahead::perception
