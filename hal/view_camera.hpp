// ViewCamera: what the robot's camera saw at a decision's time, looking in a chosen
// direction, rendered for the planners (the Brain's view v_k of an option). Non-RT: the
// planner threads call it, at a size a vision model can use; the loop's part (keeping
// what the views are rendered from) is the backend's business and never waits.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace ahead::hal {

class ViewCamera {
 public:
  virtual ~ViewCamera() = default;
  // The colour view (CV_8UC3, BGR, size_px x size_px, the panorama's field of view) from
  // the robot at stamp_ns (a tick's release time), bearing_rad from its heading (left
  // positive, as the candidate paths' bearings: the robot's own frame, so odometry drift
  // does not turn the view). false with a reason when that tick's view cannot be made.
  // Any non-RT thread.
  virtual bool view(int64_t stamp_ns, double bearing_rad, int size_px, cv::Mat& bgr, std::string& why) = 0;
};

}  // namespace ahead::hal
