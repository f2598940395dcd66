// hal::Sensors: the panoramic RGB-D camera. Frames (hal/camera.hpp) are preallocated by
// the reader (PanoramaFrame::allocate at configure time) and filled in place, so reading
// a frame on the real-time path allocates nothing.
#pragma once

#include "hal/camera.hpp"
#include "rt/status.hpp"

namespace ahead::hal {

class Sensors {
 public:
  virtual ~Sensors() = default;
  virtual const CameraSpec& camera_spec() const noexcept = 0;
  // Fills frame (allocated for camera_spec()) with the newest panorama; kUnavailable
  // when the sensor has nothing newer than the last read.
  virtual rt::Status read_panorama(PanoramaFrame& frame) noexcept = 0;
};

}  // namespace ahead::hal
