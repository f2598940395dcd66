#include "sim_hal/topdown.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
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

void draw_static(Canvas& c, const Episode& e, const TopdownStyle& style) {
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

void draw_low_boxes(Canvas& c, const WorldMap& map) {
  for (const LowBox& box : map.low_boxes()) {
    const cv::Point a = c.px(box.min_m), b = c.px(box.max_m);
    cv::rectangle(c.image, a, b, cv::Scalar(120, 170, 210), -1);
    cv::rectangle(c.image, a, b, cv::Scalar(40, 95, 150), 1);
  }
}

bool write_png(const std::string& path, const cv::Mat& image, std::string& error) {
  try {
    if (!cv::imwrite(path, image)) {
      error = "cannot write " + path;
      return false;
    }
  } catch (const cv::Exception& e) {
    error = "cannot write " + path + ": " + e.what();
    return false;
  }
  return true;
}

void put_text(Canvas& c, const std::string& text, const Point2& at_m, const cv::Scalar& color) {
  cv::putText(c.image, text, c.px(at_m) + cv::Point(4, -4), cv::FONT_HERSHEY_SIMPLEX, 0.35, color, 1, cv::LINE_AA);
}

std::string format(const char* f, double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

cv::Mat draw_scenario(const Scenario& scenario, const TopdownStyle& style) {
  const Episode& e = scenario.episode;
  Canvas c = base_canvas(*e.map, style);
  draw_low_boxes(c, *e.map);
  for (const LowBox& box : e.map->low_boxes())
    put_text(c, format("%.2f m", box.height_m), Point2{box.min_m.x_m, box.max_m.y_m}, cv::Scalar(40, 95, 150));
  for (const Door& d : scenario.doors)
    cv::rectangle(c.image, c.px(d.min_m()), c.px(d.max_m()), cv::Scalar(0, 170, 230), 2);
  draw_static(c, e, style);
  const hal::Pose2D& s = e.start;
  cv::arrowedLine(c.image, c.px(Point2{s.x_m, s.y_m}),
                  c.px(Point2{s.x_m + 0.8 * std::cos(s.yaw_rad), s.y_m + 0.8 * std::sin(s.yaw_rad)}),
                  cv::Scalar(0, 120, 0), 2, cv::LINE_AA, 0, 0.3);
  const int default_radius_px = std::max(2, static_cast<int>(CrowdParams{}.radius_m * c.scale));
  auto radius_px = [&](const PersonSpec& p) {
    return p.radius_m ? std::max(2, static_cast<int>(*p.radius_m * c.scale)) : default_radius_px;
  };
  for (size_t i = 0; i < e.people.size(); ++i) {
    const PersonSpec& p = e.people[i];
    const cv::Scalar color = trail_color(i);
    Point2 prev = p.start_m;
    for (const Point2& w : p.waypoints) {
      cv::arrowedLine(c.image, c.px(prev), c.px(w), color, 1, cv::LINE_AA, 0,
                      std::min(0.5, 12.0 / (1 + norm(w - prev) * c.scale)));
      prev = w;
    }
    cv::circle(c.image, c.px(p.start_m), radius_px(p), color, -1, cv::LINE_AA);
    if (p.start_time_s > 0) put_text(c, format("%.1f s", p.start_time_s), p.start_m, color);
  }
  for (const WalkerGroup& g : e.walker_groups) {
    const Region& r = e.regions[static_cast<size_t>(g.region)];
    cv::rectangle(c.image, c.px(r.min_m), c.px(r.max_m), cv::Scalar(160, 60, 120), 1);
    put_text(c, std::to_string(g.count) + " random walkers", Point2{r.min_m.x_m, r.min_m.y_m},
             cv::Scalar(160, 60, 120));
  }
  for (const FlowSpec& f : e.flows) {
    cv::rectangle(c.image, c.px(f.from.min_m), c.px(f.from.max_m), cv::Scalar(40, 170, 60), 1);
    cv::rectangle(c.image, c.px(f.to.min_m), c.px(f.to.max_m), cv::Scalar(40, 40, 220), 1);
    cv::arrowedLine(c.image, c.px(0.5 * (f.from.min_m + f.from.max_m)), c.px(0.5 * (f.to.min_m + f.to.max_m)),
                    cv::Scalar(40, 120, 40), 2, cv::LINE_AA, 0, 0.05);
    put_text(c, format("flow %.1f/min", f.rate_per_s * 60.0), 0.5 * (f.from.min_m + f.from.max_m),
             cv::Scalar(40, 120, 40));
  }
  cv::putText(c.image, e.id, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return c.image;
}

bool write_scenario_png(const std::string& path, const Scenario& scenario, std::string& error,
                        const TopdownStyle& style) {
  return write_png(path, draw_scenario(scenario, style), error);
}

bool write_episode_png(const std::string& path, const SimWorld& world, const std::string& title, std::string& error,
                       const TopdownStyle& style) {
  Canvas c = base_canvas(world.map(), style);
  const EpisodeTrace& trace = world.trace();
  draw_low_boxes(c, world.map());
  draw_static(c, world.episode(), style);
  for (size_t i = 0; i < trace.people.size(); ++i) {
    const auto& trail = trace.people[i];
    for (size_t k = 1; k < trail.size(); ++k) {
      if (std::isfinite(trail[k - 1].x_m) && std::isfinite(trail[k].x_m))  // NaN: a flow slot's break
        cv::line(c.image, c.px(trail[k - 1]), c.px(trail[k]), trail_color(i), 1, cv::LINE_AA);
    }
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
  return write_png(path, c.image, error);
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
    draw_static(c, world.episode(), style);
    const size_t upto = static_cast<size_t>(static_cast<double>(f) * steps_per_sample) + 1;
    draw_robot_path(c, trace, upto);
    for (size_t i = 0; i < trace.people.size(); ++i) {
      if (f < trace.people[i].size() && std::isfinite(trace.people[i][f].x_m)) {
        cv::circle(c.image, c.px(trace.people[i][f]), std::max(2, static_cast<int>(0.25 * c.scale)), trail_color(i),
                   -1);
      }
    }
    writer.write(c.image);
  }
  return true;
}

}  // namespace ahead::sim
