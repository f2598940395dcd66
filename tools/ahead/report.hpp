// JSON forms of results shared by the subcommands (episode, eval, bench).
#pragma once

#include <nlohmann/json.hpp>

#include "sim_hal/metrics.hpp"

namespace ahead::cli {

// Every per-episode metric under its documented name; non-finite values become null.
nlohmann::json metrics_json(const sim::EpisodeMetrics& m);
// A double as JSON, null when not finite.
nlohmann::json finite_or_null(double value);

}  // namespace ahead::cli
