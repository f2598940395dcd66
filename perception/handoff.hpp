// What the perception stages hand each other and their readers (the PRA, the agents)
// on the loop thread. Each datum has one writer, the stage named; readers hold const
// references. firmware_like/task_table.hpp lists, per stage, which of them it reads and
// writes, and the stage constructors (perception/stages.hpp) take exactly those.
#pragma once

#include <cstdint>

#include "hal/camera.hpp"
#include "hal/types.hpp"
#include "perception/depth_scan.hpp"
#include "perception/detector.hpp"
#include "perception/grid.hpp"
#include "perception/local_grid.hpp"
#include "perception/sogm.hpp"
#include "perception/types.hpp"
#include "rt/double_buffer.hpp"

namespace ahead::perception {

// perception_input -> every perception stage: this tick's input.
struct FrameInput {
  const hal::PanoramaFrame* frame = nullptr;  // the new frame of this tick; null when none
  hal::OdometrySample odometry;               // the latest
  int64_t now_ns = 0;                         // the tick's release
};

// scan -> waypoints, tracking, forecast, mapping, PRA, agents. The scan stage computes
// into scans.back() and publishes it (a pointer swap) only when it was on time, so a
// late or empty scan never replaces the last good one.
struct ScanOutput {
  rt::DoubleBuffer<DepthScan> scans;                         // the scan stage's
  const DepthScan& depth() const { return scans.newest(); }  // of the last fresh frame
  bool fresh = false;    // depth is from this tick's frame (else later stages keep their results)
  int64_t stamp_ns = 0;  // that frame's capture time (its age tells whether perception is blind)
  bool usable = true;    // false after an unusable frame (no valid pixel): the reflex must not trust depth
};

// waypoints -> agents: the free-space grid of the last fresh scan, owned by the waypoint
// stage (which of its two grids was committed last).
struct FreeSpaceOutput {
  const LocalGrid* grid = nullptr;
};

// forecast -> PRA, agents: the newest SOGM, swapped in without a copy (~630 KiB).
using SogmOutput = rt::DoubleBuffer<Sogm>;

// mapping -> tracking and forecast (of the next perception tick): the newest static map
// from the mapping thread, swapped in without a copy.
using StaticMapOutput = rt::DoubleBuffer<StaticGrid>;

// The outputs the PRA and the agents read: the hand-offs by const reference; the
// double-buffered ones are read through their accessors, which give the committed buffer.
struct PerceptionOutputs {
  const ScanOutput& scan;                // scan
  const PathSet& paths;                  // waypoints: the candidate paths (their stamp tells their age)
  const FreeSpaceOutput& free_space_of;  // waypoints: of the last fresh frame
  const DetectionList& detections;       // tracking
  const TrackSet& tracks;                // tracking
  const SogmOutput& sogm_of;             // forecast
  const LocalGrid& free_space() const { return *free_space_of.grid; }
  const Sogm& sogm() const { return sogm_of.newest(); }
};

}  // namespace ahead::perception
