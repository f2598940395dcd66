#include "tools/ahead/report.hpp"

#include <cmath>

namespace ahead::cli {

nlohmann::json finite_or_null(double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(); }

nlohmann::json metrics_json(const sim::EpisodeMetrics& m) {
  return {{"NE", m.NE_m},
          {"collisions", m.collisions},
          {"collisions_human", m.collisions_human},
          {"collisions_wall", m.collisions_wall},
          {"contacts_human", m.contacts_human},
          {"success", m.success},
          {"success_h", m.success_h},
          {"stopped", m.stopped},
          {"timed_out", m.timed_out},
          {"steps", m.steps},
          {"time_s", m.time_s},
          {"path_length_m", m.path_length_m},
          {"shortest_path_m", m.shortest_path_m},
          {"SPL", m.SPL},
          {"min_human_dist_m", finite_or_null(m.min_human_dist_m)},
          {"intimate_frac", m.intimate_frac},
          {"personal_frac", m.personal_frac},
          {"wait_time_s", m.wait_time_s}};
}

}  // namespace ahead::cli
