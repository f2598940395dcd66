// `ahead eval` reports: per-episode records -> summary.json, table.md and the metric
// plots. Shared by eval and eval-merge (which rebuilds them from merged records).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ahead::cli {

// The agents of `--agents all`, in table order.
const std::vector<std::string>& eval_agents();

// summary.json's "agents" object: HA-VLN metrics (NE, TCR, CR, SR), the human-only
// variants and the social and planner figures, per agent, from the records.
nlohmann::json summarize(const std::vector<nlohmann::json>& records, const std::vector<std::string>& agents);
// summary.json's "paired" object: reference against each other agent on the episodes
// both ran ("<reference> vs <agent>": episodes, only_<reference>, only_other (solved by
// one of the two), SR_diff, CR_h_diff and their 95 % paired-bootstrap intervals); empty
// when reference did not run.
nlohmann::json compare_paired(const std::vector<nlohmann::json>& records, const std::vector<std::string>& agents,
                              const std::string& reference);
// table.md's statistics: every agent's intervals, then the comparisons of "ahead" with
// the others (compare_paired's), in the agents' order.
std::string render_statistics(const nlohmann::json& agents_summary, const nlohmann::json& paired,
                              const std::vector<std::string>& agents);
// The paper's Table 1/2 layout, then human-only and social columns.
std::string render_table(const nlohmann::json& agents_summary, const std::vector<std::string>& agents,
                         const std::string& title);
// Bars per metric across agents (PNG); false with error when it cannot be written.
[[nodiscard]] bool write_metric_plots(const std::string& path, const nlohmann::json& agents_summary,
                                      const std::vector<std::string>& agents, std::string& error);
// A density sweep: SR and CR_h of each agent against the crowd density (one summary per
// density, in the same order).
[[nodiscard]] bool write_density_plot(const std::string& path, const std::vector<double>& densities,
                                      const std::vector<nlohmann::json>& summaries,
                                      const std::vector<std::string>& agents, std::string& error);
std::string format_number(double v);  // "0.05", "0.1", "2" (no trailing zeros)

// Writes summary.json, table.md and metrics.png into dir.
[[nodiscard]] bool write_eval_reports(const std::string& dir, const std::vector<nlohmann::json>& records,
                                      const std::vector<std::string>& agents, const nlohmann::json& config,
                                      std::string& error);

}  // namespace ahead::cli
