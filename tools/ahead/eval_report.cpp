#include "tools/ahead/eval_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rt/random.hpp"
#include "tools/ahead/eval_stats.hpp"
#include "tools/ahead/output.hpp"

namespace ahead::cli {

const std::vector<std::string>& eval_agents() {
  static const std::vector<std::string> agents = {"reactive",
                                                  "anticipatory",
                                                  "ahead",
                                                  "ahead-no-pra",
                                                  "ahead-serial",
                                                  "ahead-no-cerebellum",
                                                  "ahead-no-pra-no-cerebellum"};
  return agents;
}

namespace {

// The metrics with confidence intervals, each an episode's value (outcomes as 0/1).
struct EpisodeMetric {
  const char* key;
  double (*of)(const nlohmann::json& record);
};
constexpr EpisodeMetric kIntervalMetrics[] = {
    {"SR", [](const nlohmann::json& r) { return r.at("success").get<bool>() ? 1.0 : 0.0; }},
    {"CR", [](const nlohmann::json& r) { return r.at("collisions").get<int>() > 0 ? 1.0 : 0.0; }},
    {"CR_h", [](const nlohmann::json& r) { return r.at("collisions_human").get<int>() > 0 ? 1.0 : 0.0; }},
    {"NE", [](const nlohmann::json& r) { return r.at("NE").get<double>(); }},
    {"SPL", [](const nlohmann::json& r) { return r.at("SPL").get<double>(); }},
};
// Fixed: the intervals are part of the report, which is the same for a seed.
constexpr uint64_t kBootstrapSeed = 0x5eed'b007'57a7'5ULL;
constexpr const char* kPairedReference = "ahead";  // the method the others are compared with
double round4(double v) { return std::round(v * 1e4) / 1e4; }
nlohmann::json interval_json(const Interval& i) { return nlohmann::json::array({round4(i.low), round4(i.high)}); }

}  // namespace

nlohmann::json summarize(const std::vector<nlohmann::json>& records, const std::vector<std::string>& agents) {
  nlohmann::json out = nlohmann::json::object();
  for (const std::string& agent : agents) {
    double n = 0, ne = 0, tcr = 0, cr = 0, sr = 0, tcr_h = 0, cr_h = 0, sr_h = 0, spl = 0, intimate = 0, personal = 0;
    double min_dist = 0, min_dist_n = 0, switches = 0, minutes = 0, fallbacks = 0, reflex = 0, misses = 0, wait = 0,
           failsafe = 0;
    std::map<std::string, double> fallback_reasons;  // the hierarchical agents' (results.jsonl fallback_reasons)
    for (const nlohmann::json& r : records) {
      if (r.at("agent") != agent) continue;
      ++n;
      const int collisions = r.at("collisions").get<int>(), human = r.at("collisions_human").get<int>();
      ne += r.at("NE").get<double>();
      tcr += collisions;
      cr += collisions > 0;
      sr += r.at("success").get<bool>();
      tcr_h += human;
      cr_h += human > 0;
      sr_h += r.at("success_h").get<bool>();
      spl += r.at("SPL").get<double>();
      intimate += r.at("intimate_frac").get<double>();
      personal += r.at("personal_frac").get<double>();
      wait += r.at("wait_time_s").get<double>();
      if (!r.at("min_human_dist_m").is_null()) {
        min_dist += r.at("min_human_dist_m").get<double>();
        ++min_dist_n;
      }
      switches += r.value("brain_switches", 0);
      minutes += r.at("time_s").get<double>() / 60.0;
      fallbacks += r.value("fallbacks", 0);
      if (r.contains("fallback_reasons")) {
        for (const auto& [reason, count] : r["fallback_reasons"].items())
          fallback_reasons[reason] += count.get<double>();
      }
      reflex += r.value("reflex_stops", 0);
      misses += r.value("deadline_misses", 0);
      failsafe += r.value("failsafe_transitions", 0);
    }
    if (n == 0) continue;
    nlohmann::json reasons = nlohmann::json::object();
    for (const auto& [reason, count] : fallback_reasons) reasons[reason] = round4(count / n);
    nlohmann::json intervals = nlohmann::json::object();
    for (size_t m = 0; m < std::size(kIntervalMetrics); ++m) {
      std::vector<double> values;
      for (const nlohmann::json& r : records) {
        if (r.at("agent") == agent) values.push_back(kIntervalMetrics[m].of(r));
      }
      intervals[kIntervalMetrics[m].key] =
          interval_json(bootstrap_mean_interval(values, rt::derive_seed(kBootstrapSeed, m)));
    }
    out[agent] = {{"episodes", static_cast<int>(n)},
                  {"NE", round4(ne / n)},
                  {"TCR", round4(tcr / n)},
                  {"CR", round4(cr / n)},
                  {"SR", round4(sr / n)},
                  {"TCR_h", round4(tcr_h / n)},
                  {"CR_h", round4(cr_h / n)},
                  {"SR_h", round4(sr_h / n)},
                  {"SPL", round4(spl / n)},
                  {"min_human_dist", min_dist_n > 0 ? nlohmann::json(round4(min_dist / min_dist_n)) : nlohmann::json()},
                  {"intimate_frac", round4(intimate / n)},
                  {"personal_frac", round4(personal / n)},
                  {"wait_time_s", round4(wait / n)},
                  {"switches_per_min", minutes > 0 ? round4(switches / minutes) : 0.0},
                  {"fallbacks", round4(fallbacks / n)},
                  {"fallback_reasons", std::move(reasons)},  // per episode
                  {"reflex_stops", round4(reflex / n)},
                  {"deadline_misses", static_cast<int64_t>(misses)},
                  {"failsafe_transitions", static_cast<int64_t>(failsafe)},
                  {"ci95", std::move(intervals)}};
  }
  return out;
}

nlohmann::json compare_paired(const std::vector<nlohmann::json>& records, const std::vector<std::string>& agents,
                              const std::string& reference) {
  nlohmann::json out = nlohmann::json::object();
  if (std::find(agents.begin(), agents.end(), reference) == agents.end()) return out;
  std::map<size_t, const nlohmann::json*> mine;
  for (const nlohmann::json& r : records) {
    if (r.at("agent") == reference) mine[r.at("episode_index").get<size_t>()] = &r;
  }
  for (const std::string& other : agents) {
    if (other == reference) continue;
    std::vector<double> sr_a, sr_b, crh_a, crh_b;
    int only_reference = 0, only_other = 0;
    for (const nlohmann::json& r : records) {
      if (r.at("agent") != other) continue;
      const auto it = mine.find(r.at("episode_index").get<size_t>());
      if (it == mine.end()) continue;
      const nlohmann::json& a = *it->second;
      sr_a.push_back(kIntervalMetrics[0].of(a));
      sr_b.push_back(kIntervalMetrics[0].of(r));
      crh_a.push_back(kIntervalMetrics[2].of(a));
      crh_b.push_back(kIntervalMetrics[2].of(r));
      only_reference += sr_a.back() > sr_b.back();
      only_other += sr_b.back() > sr_a.back();
    }
    if (sr_a.empty()) continue;
    const auto mean_difference = [](const std::vector<double>& a, const std::vector<double>& b) {
      double sum = 0.0;
      for (size_t i = 0; i < a.size(); ++i) sum += a[i] - b[i];
      return sum / static_cast<double>(a.size());
    };
    out[reference + " vs " + other] = {
        {"episodes", sr_a.size()},
        {"only_" + reference, only_reference},
        {"only_other", only_other},
        {"SR_diff", round4(mean_difference(sr_a, sr_b))},
        {"SR_mcnemar_p", round4(mcnemar_exact_p(only_reference, only_other))},
        {"SR_diff_ci95", interval_json(paired_difference_interval(sr_a, sr_b, rt::derive_seed(kBootstrapSeed, 100)))},
        {"CR_h_diff", round4(mean_difference(crh_a, crh_b))},
        {"CR_h_diff_ci95",
         interval_json(paired_difference_interval(crh_a, crh_b, rt::derive_seed(kBootstrapSeed, 102)))}};
  }
  return out;
}

std::string render_statistics(const nlohmann::json& s, const nlohmann::json& paired,
                              const std::vector<std::string>& agents) {
  std::string t = "\n95 % confidence intervals (percentile bootstrap over episodes, 2000 resamples):\n\n";
  t += "| Agent | SR | CR | CR_h | NE (m) | SPL |\n|---|---|---|---|---|---|\n";
  char row[256];
  const auto cell = [](const nlohmann::json& i) {
    char text[48];
    std::snprintf(text, sizeof text, "%.2f-%.2f", i[0].get<double>(), i[1].get<double>());
    return std::string(text);
  };
  for (const std::string& agent : agents) {
    if (!s.contains(agent) || !s[agent].contains("ci95")) continue;
    const nlohmann::json& c = s[agent]["ci95"];
    std::snprintf(row, sizeof row, "| %s | %s | %s | %s | %s | %s |\n", agent.c_str(), cell(c["SR"]).c_str(),
                  cell(c["CR"]).c_str(), cell(c["CR_h"]).c_str(), cell(c["NE"]).c_str(), cell(c["SPL"]).c_str());
    t += row;
  }
  if (paired.empty()) return t;
  t += "\nPaired by episode (A = the first agent named; a difference whose interval contains 0 does not separate "
       "them; McNemar: the exact two-sided p of the only-A against the only-B episodes):\n\n| Pair | episodes | only A "
       "solved | only B solved | SR A-B [95 % CI] | McNemar p | CR_h A-B [95 % CI] |\n"
       "|---|---|---|---|---|---|---|\n";
  for (const std::string& agent : agents) {  // in the table's order (the object's keys are sorted)
    const std::string pair = std::string(kPairedReference) + " vs " + agent;
    if (!paired.contains(pair)) continue;
    const nlohmann::json& p = paired[pair];
    const auto difference = [&](const char* key) {
      const nlohmann::json& i = p[std::string(key) + "_ci95"];
      char text[96];
      std::snprintf(text, sizeof text, "%+.3f [%+.3f, %+.3f]%s", p[key].get<double>(), i[0].get<double>(),
                    i[1].get<double>(), i[0].get<double>() <= 0.0 && 0.0 <= i[1].get<double>() ? " (0 inside)" : "");
      return std::string(text);
    };
    std::snprintf(row, sizeof row, "| %s | %d | %d | %d | %s | %.3f | %s |\n", pair.c_str(), p["episodes"].get<int>(),
                  p[std::string("only_") + kPairedReference].get<int>(), p["only_other"].get<int>(),
                  difference("SR_diff").c_str(), p["SR_mcnemar_p"].get<double>(), difference("CR_h_diff").c_str());
    t += row;
  }
  return t;
}

std::string render_table(const nlohmann::json& s, const std::vector<std::string>& agents, const std::string& title) {
  std::string t = "### " + title + "\n\n";
  t += "| Agent | NE ↓ | TCR ↓ | CR ↓ | SR ↑ | TCR_h ↓ | CR_h ↓ | SR_h ↑ | SPL ↑ | min dist (m) ↑ | intimate ↓ | "
       "personal ↓ "
       "| wait (s) | switches/min | fallbacks | episodes |\n";
  t += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char row[512];
  for (const std::string& agent : agents) {
    if (!s.contains(agent)) continue;
    const nlohmann::json& a = s[agent];
    const std::string dist =
        a["min_human_dist"].is_null() ? "-" : std::to_string(a["min_human_dist"].get<double>()).substr(0, 4);
    std::snprintf(
        row, sizeof row,
        "| %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %s | %.3f | %.3f | %.1f | %.1f | %.2f | %d |\n",
        agent.c_str(), a["NE"].get<double>(), a["TCR"].get<double>(), a["CR"].get<double>(), a["SR"].get<double>(),
        a["TCR_h"].get<double>(), a["CR_h"].get<double>(), a["SR_h"].get<double>(), a["SPL"].get<double>(),
        dist.c_str(), a["intimate_frac"].get<double>(), a["personal_frac"].get<double>(),
        a["wait_time_s"].get<double>(), a["switches_per_min"].get<double>(), a["fallbacks"].get<double>(),
        a["episodes"].get<int>());
    t += row;
  }
  return t;
}

namespace {
// One colour per agent, in the table's order (the plots share them).
const cv::Scalar kAgentColors[] = {{180, 120, 60}, {60, 160, 220}, {40, 40, 200},   {90, 90, 200},
                                   {120, 60, 180}, {60, 180, 120}, {140, 140, 140}, {30, 100, 30}};

// Four agents per row from y0, column_w apart.
void draw_legend(cv::Mat& image, const std::vector<std::string>& agents, int y0, int column_w) {
  for (size_t i = 0; i < agents.size(); ++i) {
    const int x = 20 + static_cast<int>(i % 4) * column_w, y = y0 + static_cast<int>(i / 4) * 28;
    cv::rectangle(image, {x, y}, {x + 14, y + 14}, kAgentColors[i % 8], cv::FILLED);
    cv::putText(image, agents[i], {x + 20, y + 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  }
}

bool write_png(const std::string& path, const cv::Mat& image, std::string& error) {
  const std::string tmp = path + ".tmp.png";
  if (!cv::imwrite(tmp, image) || std::rename(tmp.c_str(), path.c_str()) != 0) {
    error = "cannot write " + path;
    return false;
  }
  return true;
}
}  // namespace

bool write_metric_plots(const std::string& path, const nlohmann::json& s, const std::vector<std::string>& agents,
                        std::string& error) {
  struct Metric {
    const char* key;
    const char* label;
  };
  const Metric metrics[] = {{"SR", "SR (up)"},     {"CR", "CR (down)"},   {"TCR", "TCR (down)"},
                            {"NE", "NE m (down)"}, {"SR_h", "SR_h (up)"}, {"SPL", "SPL (up)"}};
  std::vector<std::string> present;
  for (const std::string& a : agents) {
    if (s.contains(a)) present.push_back(a);
  }
  const int panel_w = 420, panel_h = 260, cols = 3, rows = 2,
            legend_h = 28 * ((static_cast<int>(present.size()) + 3) / 4);
  cv::Mat image(panel_h * rows + legend_h, panel_w * cols, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int m = 0; m < 6; ++m) {
    const int x0 = (m % cols) * panel_w, y0 = (m / cols) * panel_h;
    double top = 1e-9;
    for (const std::string& a : present) top = std::max(top, s[a][metrics[m].key].get<double>());
    cv::putText(image, metrics[m].label, {x0 + 10, y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
    const int base = y0 + panel_h - 20, height = panel_h - 60;
    const int bar_w = present.empty() ? 10 : (panel_w - 40) / static_cast<int>(present.size());
    for (size_t i = 0; i < present.size(); ++i) {
      const double v = s[present[i]][metrics[m].key].get<double>();
      const int h = static_cast<int>(height * v / top);
      const int bx = x0 + 20 + static_cast<int>(i) * bar_w;
      cv::rectangle(image, {bx + 4, base - h}, {bx + bar_w - 4, base}, kAgentColors[i % 8], cv::FILLED);
      char value[32];
      std::snprintf(value, sizeof value, "%.2f", v);
      cv::putText(image, value, {bx + 4, base - h - 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1, cv::LINE_AA);
    }
  }
  // Legend: the bars' colours, in the table's order.
  draw_legend(image, present, panel_h * rows + 8, panel_w * cols / 4);
  return write_png(path, image, error);
}

// "0.05", "0.1", "2" (no trailing zeros).
std::string format_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

bool write_density_plot(const std::string& path, const std::vector<double>& densities,
                        const std::vector<nlohmann::json>& summaries, const std::vector<std::string>& agents,
                        std::string& error) {
  struct Metric {
    const char* key;
    const char* label;
  };
  const Metric metrics[] = {{"SR", "SR (up) vs people/m^2"}, {"CR_h", "CR_h (down) vs people/m^2"}};
  const int panel_w = 520, panel_h = 340, legend_h = 28 * ((static_cast<int>(agents.size()) + 3) / 4);
  cv::Mat image(panel_h + legend_h, panel_w * 2, CV_8UC3, cv::Scalar(255, 255, 255));
  const double d_max = densities.empty() ? 1.0 : *std::max_element(densities.begin(), densities.end());
  for (int m = 0; m < 2; ++m) {
    const int x0 = m * panel_w + 50, y0 = 40, w = panel_w - 80, h = panel_h - 90;
    double top = m == 0 ? 1.0 : 0.0;  // SR on [0, 1]; CR_h up to its largest value
    for (const nlohmann::json& s : summaries) {
      for (const std::string& a : agents) {
        if (s.contains(a)) top = std::max(top, s[a][metrics[m].key].get<double>());
      }
    }
    top = std::max(top, 0.05);
    cv::putText(image, metrics[m].label, {x0, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
    cv::rectangle(image, {x0, y0}, {x0 + w, y0 + h}, {200, 200, 200});
    auto at = [&](double d, double v) {
      return cv::Point(x0 + static_cast<int>(w * d / std::max(d_max, 1e-9)), y0 + h - static_cast<int>(h * v / top));
    };
    for (double d : densities) {
      cv::putText(image, format_number(d), at(d, 0.0) + cv::Point(-12, 18), cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1,
                  cv::LINE_AA);
    }
    for (double v : {0.0, top / 2, top}) {
      char label[16];
      std::snprintf(label, sizeof label, "%.2f", v);
      cv::putText(image, label, at(0.0, v) + cv::Point(-44, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1,
                  cv::LINE_AA);
    }
    for (size_t i = 0; i < agents.size(); ++i) {
      cv::Point previous;
      bool has_previous = false;
      for (size_t j = 0; j < densities.size(); ++j) {
        if (!summaries[j].contains(agents[i])) continue;
        const cv::Point p = at(densities[j], summaries[j][agents[i]][metrics[m].key].get<double>());
        cv::circle(image, p, 4, kAgentColors[i % 8], cv::FILLED, cv::LINE_AA);
        if (has_previous) cv::line(image, previous, p, kAgentColors[i % 8], 2, cv::LINE_AA);
        previous = p;
        has_previous = true;
      }
    }
  }
  draw_legend(image, agents, panel_h + 4, panel_w / 2);
  return write_png(path, image, error);
}

bool write_eval_reports(const std::string& dir, const std::vector<nlohmann::json>& records,
                        const std::vector<std::string>& agents, const nlohmann::json& config, std::string& error) {
  const nlohmann::json agents_summary = summarize(records, agents);
  const nlohmann::json paired = compare_paired(records, agents, kPairedReference);
  const nlohmann::json summary = {{"config", config}, {"agents", agents_summary}, {"paired", paired}};
  if (!write_json_file(dir + "/summary.json", summary, error)) return false;
  std::string title = "AHead eval: " + config.value("episodes", std::string("?"));
  if (config.contains("sample") && config["sample"].get<int>() > 0)
    title += ", sample " + std::to_string(config["sample"].get<int>());
  title += ", seed " + std::to_string(config.value("seed", 0ULL));
  if (config.value("repeat", 1) > 1) title += ", " + std::to_string(config["repeat"].get<int>()) + " crowd seeds each";
  if (config.contains("crowd_density_per_m2"))
    title += ", " + format_number(config["crowd_density_per_m2"].get<double>()) + " people/m^2";
  if (config.value("people_see_robot", false)) title += ", people see the robot";
  if (!config.value("route_hint", true)) title += ", no route hint (zero-shot)";
  if (config.value("pra", std::string("analytic")) == "learned") title += ", learned PRA";
  if (config.contains("pra_fallback")) title += ", analytic PRA (the learned one's weights failed)";
  if (config.value("depth_noise_per_m", 0.0) > 0.0)
    title += ", depth noise " + format_number(config["depth_noise_per_m"].get<double>()) + "/m";
  if (config.value("depth_dropout", 0.0) > 0.0)
    title += ", depth dropout " + format_number(config["depth_dropout"].get<double>());
  if (config.value("odometry_yaw_bias_radps", 0.0) != 0.0 || config.value("odometry_scale_error", 0.0) != 0.0) {
    title += ", odometry drift " + format_number(config["odometry_yaw_bias_radps"].get<double>()) + " rad/s " +
             format_number(config["odometry_scale_error"].get<double>() * 100.0) + " %";
  }
  if (!write_file_atomically(
          dir + "/table.md",
          render_table(agents_summary, agents, title) + render_statistics(agents_summary, paired, agents), error)) {
    return false;
  }
  return write_metric_plots(dir + "/metrics.png", agents_summary, agents, error);
}

}  // namespace ahead::cli
