// SimViewCamera: the simulated HAL's hal::ViewCamera. Every tick the loop captures the
// world's state (the robot's true pose, the people) into a ring of versioned slots:
// wait-free and preallocated, as the real-time path requires. A planner thread renders
// a view from the snapshot of the tick it asks for, with its own renderer (no noise), so
// the view of a decision is the world at that decision's tick however late the planner
// gets to it: in lockstep the same every run. The ring keeps history_ns of ticks; an
// older view is refused.
#pragma once

#include <array>
#include <memory>
#include <mutex>
#include <span>

#include "hal/camera.hpp"
#include "hal/view_camera.hpp"
#include "rt/versioned_slot.hpp"
#include "sim_hal/people.hpp"
#include "sim_hal/renderer.hpp"
#include "sim_hal/world_map.hpp"

namespace ahead::sim {

class SimViewCamera final : public hal::ViewCamera {
 public:
  // Set-up (allocates the ring). camera: the panorama's field of view, height and range;
  // the map must outlive the camera.
  void configure(const WorldMap& map, const hal::CameraSpec& camera, int64_t period_ns, int64_t history_ns);
  // Loop side, once per tick after the world stepped (stamp_ns: the tick's release time).
  void capture(int64_t stamp_ns, const hal::Pose2D& pose, std::span<const PersonState> people) noexcept;
  bool view(int64_t stamp_ns, double bearing_rad, int size_px, cv::Mat& bgr, std::string& why) override;
  size_t slots() const { return slots_; }

 private:
  struct Snapshot {
    int64_t stamp_ns = 0;
    hal::Pose2D pose;
    uint32_t people = 0;
    std::array<PersonState, kMaxPeople> person{};
  };
  size_t slot_of(int64_t stamp_ns) const noexcept;

  const WorldMap* map_ = nullptr;
  hal::CameraSpec camera_;
  int64_t period_ns_ = 1;
  int64_t history_ns_ = 0;
  size_t slots_ = 0;
  std::unique_ptr<rt::VersionedSlot<Snapshot>[]> ring_;
  Snapshot written_;         // loop side: the snapshot being captured
  std::mutex render_mutex_;  // planner threads, one render at a time
  PanoramaRenderer renderer_;
  hal::PanoramaFrame frame_;
  Snapshot read_;
};

}  // namespace ahead::sim
