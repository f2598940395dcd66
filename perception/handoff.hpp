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

// scan -> waypoints, tracking, forecast, mapping, PRA, agents.
struct ScanOutput {
  DepthScan depth;       // of the last fresh frame
  bool fresh = false;    // depth is from this tick's frame (else later stages keep their results)
  int64_t stamp_ns = 0;  // that frame's capture time (its age tells whether perception is blind)
  bool usable = true;    // false while depth holds an unusable frame's scan (no valid pixel)
};

// mapping -> tracking and forecast (of the next perception tick): the newest static map
// from the mapping thread, swapped in without a copy.
using StaticMapOutput = rt::DoubleBuffer<StaticGrid>;

// The outputs the PRA and the agents read, by const reference.
struct PerceptionOutputs {
  const ScanOutput& scan;           // scan
  const PathSet& paths;             // waypoints: the candidate paths (their stamp tells their age)
  const LocalGrid& free_space;      // waypoints: of the last fresh frame
  const DetectionList& detections;  // tracking
  const TrackSet& tracks;           // tracking
  const Sogm& sogm;                 // forecast
};

}  // namespace ahead::perception
