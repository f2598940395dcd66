#include "sim_hal/renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace ahead::sim {
namespace {

// Where a column's ray crosses a low box: [enter_m, leave_m] of horizontal range.
struct BoxSpan {
  double enter_m = 0.0, leave_m = 0.0, height_m = 0.0;
};
constexpr size_t kMaxBoxSpans = 16;  // per column: the nearest 16 boxes a ray crosses are drawn

// Slab test of the ray origin + s * dir (s >= 0) against the box's footprint.
bool box_span(const LowBox& box, const Point2& origin, const Point2& dir, BoxSpan& out) {
  double enter = 0.0, leave = std::numeric_limits<double>::infinity();
  const double o[2] = {origin.x_m, origin.y_m}, d[2] = {dir.x_m, dir.y_m};
  const double lo[2] = {box.min_m.x_m, box.min_m.y_m}, hi[2] = {box.max_m.x_m, box.max_m.y_m};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (o[k] < lo[k] || o[k] > hi[k]) return false;
      continue;
    }
    double a = (lo[k] - o[k]) / d[k], b = (hi[k] - o[k]) / d[k];
    if (a > b) std::swap(a, b);
    enter = std::max(enter, a);
    leave = std::min(leave, b);
  }
  if (enter > leave) return false;
  out = {enter, leave, box.height_m};
  return true;
}

}  // namespace

cv::Vec3b person_color(uint16_t id) {
  // Saturated warm colours, distinct from the grey walls and the brown floor.
  static const cv::Vec3b palette[] = {{40, 40, 220},  {40, 160, 240}, {200, 40, 200}, {40, 200, 60},
                                      {220, 120, 40}, {120, 40, 220}, {40, 220, 200}, {160, 60, 120}};
  return palette[id % (sizeof(palette) / sizeof(palette[0]))];
}

void PanoramaRenderer::configure(const hal::CameraSpec& camera, const DepthNoise& noise) {
  camera_ = camera;
  noise_ = noise;
  const int w = camera.width_px, h = camera.height_px;
  column_offset_rad_.resize(static_cast<size_t>(w));
  column_depth_scale_.resize(static_cast<size_t>(w));
  pixel_tan_elevation_.resize(static_cast<size_t>(w * h));
  for (int c = 0; c < w; ++c) {
    // Image x grows to the right, which is clockwise (negative yaw) in REP-103.
    const double x = camera.column_tan(c);
    column_offset_rad_[static_cast<size_t>(c)] = -std::atan(x);
    column_depth_scale_[static_cast<size_t>(c)] = 1.0 / std::sqrt(1.0 + x * x);
    for (int r = 0; r < h; ++r) pixel_tan_elevation_[static_cast<size_t>(c * h + r)] = camera.tan_elevation(c, r);
  }
}

void PanoramaRenderer::render(const WorldMap& map, std::span<const PersonState> people, const hal::Pose2D& pose,
                              hal::PanoramaFrame& frame, rt::Rng& rng) noexcept {
  const hal::CameraSpec& cam = camera_;
  const int w = cam.width_px, h = cam.height_px;
  const double eye_m = cam.camera_height_m;
  const double ceiling_m = map.ceiling_height_m();
  const double max_range = cam.max_depth_m * 1.5;  // horizontal range that can still be in depth range
  const Point2 origin{pose.x_m, pose.y_m};
  const bool noisy = noise_.stddev_per_m > 0.0 || noise_.dropout_prob > 0.0;

  for (int v = 0; v < cam.views; ++v) {
    cv::Mat& depth = frame.depth_m[static_cast<size_t>(v)];
    cv::Mat& rgb = frame.rgb[static_cast<size_t>(v)];
    const double view_yaw = pose.yaw_rad + cam.view_yaw_rad(v);
    for (int c = 0; c < w; ++c) {
      const double azimuth = view_yaw + column_offset_rad_[static_cast<size_t>(c)];
      const Point2 dir{std::cos(azimuth), std::sin(azimuth)};
      const RayHit wall = map.raycast(origin, dir, max_range);
      const double wall_s = wall.hit ? wall.distance_m : std::numeric_limits<double>::infinity();
      std::array<BoxSpan, kMaxBoxSpans> boxes;
      size_t box_count = 0;
      for (const LowBox& box : map.low_boxes()) {
        BoxSpan span;
        if (!box_span(box, origin, dir, span) || span.enter_m >= wall_s) continue;
        if (box_count < boxes.size()) {
          boxes[box_count++] = span;
        } else {  // full: the farthest gives way to a nearer one
          BoxSpan* farthest = std::max_element(
              boxes.begin(), boxes.end(), [](const BoxSpan& a, const BoxSpan& b) { return a.enter_m < b.enter_m; });
          if (span.enter_m < farthest->enter_m) *farthest = span;
        }
      }
      // Nearest person cylinder along this column (the only one any row can see: the
      // camera is below head height, so rays above a person's head rise past the others).
      double person_s = std::numeric_limits<double>::infinity();
      int person = -1;
      for (const PersonState& p : people) {
        const Point2 oc = origin - p.position_m;
        const double b = dot(oc, dir);
        const double disc = b * b - (squared_norm(oc) - p.radius_m * p.radius_m);
        if (disc < 0) continue;
        const double s = -b - std::sqrt(disc);
        if (s > 0 && s < person_s && s < wall_s) {
          person_s = s;
          person = static_cast<int>(&p - people.data());
        }
      }
      const double depth_scale = column_depth_scale_[static_cast<size_t>(c)];
      const uint8_t wall_shade = static_cast<uint8_t>(wall.x_face ? 150 : 190);
      const uint8_t shade = static_cast<uint8_t>(std::max(60.0, wall_shade - 8.0 * wall_s));
      const cv::Vec3b wall_color(shade, shade, shade);
      const cv::Vec3b person_rgb = person >= 0 ? person_color(people[static_cast<size_t>(person)].id) : cv::Vec3b();
      const double person_height_m = person >= 0 ? people[static_cast<size_t>(person)].height_m : 0.0;
      for (int r = 0; r < h; ++r) {
        const double tan_el = pixel_tan_elevation_[static_cast<size_t>(c * h + r)];
        double s;  // horizontal range to the surface hit
        cv::Vec3b color;
        const double z_at_wall = eye_m + wall_s * tan_el;
        // The nearest box face or top this pixel's ray meets.
        double box_s = std::numeric_limits<double>::infinity();
        bool box_top = false;
        for (size_t b = 0; b < box_count; ++b) {
          const BoxSpan& span = boxes[b];
          const double z_enter = eye_m + span.enter_m * tan_el;
          if (z_enter >= 0.0 && z_enter <= span.height_m) {
            if (span.enter_m < box_s) box_s = span.enter_m, box_top = false;
          } else if (z_enter > span.height_m && tan_el < 0.0) {
            const double top_s = (span.height_m - eye_m) / tan_el;
            if (top_s <= span.leave_m && top_s < box_s) box_s = top_s, box_top = true;
          }
        }
        const bool person_here =
            person >= 0 && eye_m + person_s * tan_el >= 0.0 && eye_m + person_s * tan_el <= person_height_m;
        if (box_s < (person_here ? person_s : wall_s)) {
          s = box_s;
          color = box_top ? kFurnitureTopColor : kFurnitureColor;
        } else if (person_here) {
          s = person_s;
          color = person_rgb;
        } else if (wall.hit && z_at_wall >= 0.0 && z_at_wall <= ceiling_m) {
          s = wall_s;
          color = wall_color;
        } else if (tan_el < 0.0) {
          s = eye_m / -tan_el;
          color = kFloorColor;
        } else if (tan_el > 0.0) {
          s = (ceiling_m - eye_m) / tan_el;
          color = kCeilingColor;
        } else {
          s = std::numeric_limits<double>::infinity();
          color = cv::Vec3b(0, 0, 0);
        }
        double z = s * depth_scale;
        if (noisy) {
          if (noise_.dropout_prob > 0.0 && rng.uniform() < noise_.dropout_prob) z = 0.0;
          if (noise_.stddev_per_m > 0.0 && z > 0.0) z += rng.normal() * noise_.stddev_per_m * z;
        }
        if (!(z >= cam.min_depth_m && z <= cam.max_depth_m)) z = 0.0;
        depth.at<float>(r, c) = static_cast<float>(z);
        rgb.at<cv::Vec3b>(r, c) = color;
      }
    }
  }
  frame.pose = pose;
}

}  // namespace ahead::sim
