#include "sim_hal/topdown.hpp"

#include <algorithm>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace ahead::sim {
namespace {

struct Canvas {
  cv::Mat image;
  Point2 origin_m;
  double scale = 40.0;  // px per m
  cv::Point px(const Point2& p) const {
    return {static_cast<int>((p.x_m - origin_m.x_m) * scale),
            image.rows - 1 - static_cast<int>((p.y_m - origin_m.y_m) * scale)};
  }
};

Canvas base_canvas(const WorldMap& map, const TopdownStyle& style) {
  Canvas c;
  const double w_m = map.width_cells() * map.resolution_m(), h_m = map.height_cells() * map.resolution_m();
  c.scale = std::min(style.pixels_per_m, style.max_side_px / std::max(w_m, h_m));
  c.origin_m = map.origin_m();
  cv::Mat free_flipped;
  cv::flip(map.free_mask(), free_flipped, 0);  // row 0 at the top = max y
  cv::Mat scaled;
  cv::resize(free_flipped, scaled, cv::Size(static_cast<int>(w_m * c.scale), static_cast<int>(h_m * c.scale)), 0, 0,
             cv::INTER_NEAREST);
  c.image.create(scaled.size(), CV_8UC3);
  c.image.setTo(cv::Scalar(60, 60, 60));
  c.image.setTo(cv::Scalar(245, 245, 245), scaled);
  return c;
}

cv::Scalar trail_color(size_t i) {
  static const cv::Scalar palette[] = {{40, 40, 220},  {40, 140, 240}, {200, 40, 200}, {40, 170, 60},
                                       {220, 120, 40}, {120, 40, 220}, {30, 180, 180}, {160, 60, 120}};
  return palette[i % 8];
}

void draw_static(Canvas& c, const SimWorld& world, const TopdownStyle& style) {
  const Episode& e = world.episode();
  const int goal_r = std::max(2, static_cast<int>(style.success_radius_m * c.scale));
  cv::circle(c.image, c.px(e.goal_m), goal_r, cv::Scalar(170, 210, 170), 1, cv::LINE_AA);
  Point2 prev{e.start.x_m, e.start.y_m};
  for (const Point2& w : e.route) {
    cv::line(c.image, c.px(prev), c.px(w), cv::Scalar(200, 200, 120), 1, cv::LINE_AA);
    prev = w;
  }
  cv::circle(c.image, c.px(Point2{e.start.x_m, e.start.y_m}), 6, cv::Scalar(0, 160, 0), -1, cv::LINE_AA);
  cv::drawMarker(c.image, c.px(e.goal_m), cv::Scalar(0, 0, 200), cv::MARKER_STAR, 14, 2);
}

void draw_robot_path(Canvas& c, const EpisodeTrace& trace, size_t upto) {
  for (size_t i = 1; i < std::min(upto, trace.robot.size()); ++i) {
    cv::line(c.image, c.px(Point2{trace.robot[i - 1].x_m, trace.robot[i - 1].y_m}),
             c.px(Point2{trace.robot[i].x_m, trace.robot[i].y_m}), cv::Scalar(200, 80, 0), 2, cv::LINE_AA);
  }
}

}  // namespace

bool write_episode_png(const std::string& path, const SimWorld& world, const std::string& title, std::string& error,
                       const TopdownStyle& style) {
  Canvas c = base_canvas(world.map(), style);
  const EpisodeTrace& trace = world.trace();
  draw_static(c, world, style);
  for (size_t i = 0; i < trace.people.size(); ++i) {
    const auto& trail = trace.people[i];
    for (size_t k = 1; k < trail.size(); ++k)
      cv::line(c.image, c.px(trail[k - 1]), c.px(trail[k]), trail_color(i), 1, cv::LINE_AA);
  }
  for (const PersonState& p : world.people()) {
    cv::circle(c.image, c.px(p.position_m), std::max(2, static_cast<int>(p.radius_m * c.scale)), trail_color(p.id), -1,
               cv::LINE_AA);
  }
  draw_robot_path(c, trace, trace.robot.size());
  for (const auto& hit : trace.collisions) {
    cv::drawMarker(c.image, c.px(hit.position_m), hit.human ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 140, 255),
                   cv::MARKER_TILTED_CROSS, 10, 2);
  }
  const hal::Pose2D end = world.robot_pose();
  cv::circle(c.image, c.px(Point2{end.x_m, end.y_m}),
             std::max(3, static_cast<int>(world.config().base.radius_m * c.scale)), cv::Scalar(200, 80, 0), -1,
             cv::LINE_AA);
  cv::putText(c.image, title, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  try {
    if (!cv::imwrite(path, c.image)) {
      error = "cannot write " + path;
      return false;
    }
  } catch (const cv::Exception& e) {
    error = "cannot write " + path + ": " + e.what();
    return false;
  }
  return true;
}

bool write_episode_mp4(const std::string& path, const SimWorld& world, double fps, std::string& error,
                       const TopdownStyle& style) {
  const EpisodeTrace& trace = world.trace();
  Canvas first = base_canvas(world.map(), style);
  cv::VideoWriter writer(path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, first.image.size());
  if (!writer.isOpened()) {
    error = "cannot open " + path + " for video (OpenCV videoio without an MP4 encoder?)";
    return false;
  }
  size_t frames = 0;
  for (const auto& trail : trace.people) frames = std::max(frames, trail.size());
  const double steps_per_sample =
      world.config().trail_sample_s / (static_cast<double>(world.config().period_ns) * 1e-9);
  for (size_t f = 0; f < frames; ++f) {
    Canvas c = first;
    c.image = first.image.clone();
    draw_static(c, world, style);
    const size_t upto = static_cast<size_t>(static_cast<double>(f) * steps_per_sample) + 1;
    draw_robot_path(c, trace, upto);
    for (size_t i = 0; i < trace.people.size(); ++i) {
      if (f < trace.people[i].size()) {
        cv::circle(c.image, c.px(trace.people[i][f]), std::max(2, static_cast<int>(0.25 * c.scale)), trail_color(i),
                   -1);
      }
    }
    writer.write(c.image);
  }
  return true;
}

}  // namespace ahead::sim
