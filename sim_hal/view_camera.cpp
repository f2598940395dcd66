#include "sim_hal/view_camera.hpp"

#include <algorithm>
#include <cstdio>

namespace ahead::sim {

void SimViewCamera::configure(const WorldMap& map, const hal::CameraSpec& camera, int64_t period_ns,
                              int64_t history_ns) {
  map_ = &map;
  camera_ = camera;
  period_ns_ = std::max<int64_t>(1, period_ns);
  history_ns_ = history_ns;
  slots_ = static_cast<size_t>(std::max<int64_t>(0, history_ns) / period_ns_) + 2;  // the tick itself and one spare
  ring_ = std::make_unique<rt::VersionedSlot<Snapshot>[]>(slots_);
}

size_t SimViewCamera::slot_of(int64_t stamp_ns) const noexcept {
  const int64_t tick = stamp_ns >= 0 ? stamp_ns / period_ns_ : -1 - (-1 - stamp_ns) / period_ns_;
  const auto n = static_cast<int64_t>(slots_);
  return static_cast<size_t>(((tick % n) + n) % n);
}

void SimViewCamera::capture(int64_t stamp_ns, const hal::Pose2D& pose, std::span<const PersonState> people) noexcept {
  if (slots_ == 0) return;
  written_.stamp_ns = stamp_ns;
  written_.pose = pose;
  written_.people = static_cast<uint32_t>(std::min(people.size(), kMaxPeople));
  std::copy_n(people.begin(), written_.people, written_.person.begin());
  ring_[slot_of(stamp_ns)].write(written_);
}

bool SimViewCamera::view(int64_t stamp_ns, double bearing_rad, int size_px, cv::Mat& bgr, std::string& why) {
  if (slots_ == 0) {
    why = "the view camera is not configured";
    return false;
  }
  std::lock_guard lock(render_mutex_);
  const rt::SlotRead read = ring_[slot_of(stamp_ns)].try_read(read_);
  if (read != rt::SlotRead::kOk || read_.stamp_ns != stamp_ns) {
    // A slot being written or holding a later tick has been overwritten; an empty one or
    // one holding an earlier tick has not seen this tick yet.
    const bool overwritten = read == rt::SlotRead::kBusy || (read == rt::SlotRead::kOk && read_.stamp_ns > stamp_ns);
    char text[128];
    if (overwritten) {
      std::snprintf(text, sizeof text, "the view of t = %.2f s is no longer kept (the last %.1f s are)",
                    stamp_ns * 1e-9, history_ns_ * 1e-9);
    } else {
      std::snprintf(text, sizeof text, "no view of t = %.2f s was captured", stamp_ns * 1e-9);
    }
    why = text;
    return false;
  }
  if (renderer_.camera().width_px != size_px || renderer_.camera().views != 1) {
    hal::CameraSpec spec = camera_;
    spec.views = 1;
    spec.width_px = size_px;
    spec.height_px = size_px;
    renderer_.configure(spec);
    frame_.allocate(spec);
  }
  hal::Pose2D pose = read_.pose;  // the true pose: the camera sees the world, not the odometry
  pose.yaw_rad = hal::wrap_angle(pose.yaw_rad + bearing_rad);
  rt::Rng unused(0);  // no depth noise in a planner's view
  renderer_.render(*map_, std::span<const PersonState>(read_.person.data(), read_.people), pose, frame_, unused);
  frame_.rgb[0].copyTo(bgr);
  return true;
}

}  // namespace ahead::sim
