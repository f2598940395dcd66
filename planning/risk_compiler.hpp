// Deterministic risk-schema compiler: PRA heads -> tactical summary S_k and timed risk
// events R_k (the paper's eq. 4-5).
//   level = argmax softmax(z_lvl); source flags from z_obs.
//   Events: hysteresis segmentation of U over (keypoint, step) (seed at seed_at, grow
//   through grow_at, 4-connected), interval merging of regions of the same source
//   whose keypoint and step intervals overlap or touch, and only where the robot is
//   expected (U_aligned reaches relevant_at): a region the robot will not be in when it
//   is occupied is no event. Windows describe the occupancy, so waiting out an event
//   means waiting until t_end. At most kMaxEventsPerPath, the most severe kept.
// The same input gives the same output, bit for bit. RT-safe.
#pragma once

#include "perception/types.hpp"
#include "planning/pra.hpp"
#include "planning/risk_schema.hpp"

namespace ahead::planning {

struct CompilerParams {
  float seed_at = 0.5f;
  float grow_at = 0.25f;
  float relevant_at = 0.3f;
};

void compile_path_risk(const PraHeads& heads, const perception::CandidatePath& path, const AnalyticPraParams& bands,
                       const CompilerParams& params, PathRisk& out) noexcept;

// The PRA and the compiler together: the one RT call per perception tick.
void associate_and_compile(PathRiskAssociator& pra, const perception::Sogm& sogm, const perception::PathSet& paths,
                           const AnalyticPraParams& bands, const CompilerParams& params,
                           std::array<PraHeads, kMaxPaths>& scratch, RiskSet& out) noexcept;

RiskLevel level_of(double peak_risk, const AnalyticPraParams& bands) noexcept;

// "moving person crosses keypoints 3-5 (2.1-3.4 m) between 1.0 s and 2.5 s"
void describe_event(const RiskEvent& event, rt::FixedString<111>& out) noexcept;

}  // namespace ahead::planning
