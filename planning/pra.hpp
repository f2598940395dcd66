// Path-Risk Association (PRA): SOGM + candidate paths -> per-path raw heads
// (planning/risk_schema.hpp). One interface for the analytic PRA here and the learned
// one of the paper; the deterministic compiler (risk_compiler.hpp) turns the heads
// into S_k and R_k. RT-safe: noexcept, no allocation, fixed capacity.
#pragma once

#include "perception/sogm.hpp"
#include "perception/types.hpp"
#include "planning/risk_schema.hpp"

namespace ahead::planning {

class PathRiskAssociator {
 public:
  virtual ~PathRiskAssociator() = default;
  // heads[k] for paths.paths[k]; returns the number of paths filled.
  virtual size_t associate(const perception::Sogm& sogm, const perception::PathSet& paths,
                           std::array<PraHeads, kMaxPaths>& heads) noexcept = 0;
};

// Analytic PRA: occupancy integrated inside a "virtual cylinder" around each keypoint at
// each forecast step (U), aligned with when the robot is expected there (U_aligned, u):
// a person who will have passed by then, or will come only after, is no risk.
// People: the SOGM's people mass inside the cylinder over a person's mass (pi r^2),
// i.e. the expected share of a person there (capped at 1). Static structure: the peak
// occupancy of the cells at the keypoint itself.
struct AnalyticPraParams {
  double agent_radius_m = 0.1;
  double person_radius_m = 0.25;
  double margin_m = 0.15;  // cylinder radius = agent + person + margin (people)
  // Static structure: a keypoint counts as in it when a structure cell lies within this
  // (half a lattice cell): the paths already keep their clearance from the same cells,
  // and a wider cylinder would flag every narrow corridor.
  double static_radius_m = 0.06;
  double arrival_sigma_s = 0.4;       // timing uncertainty of the arrival ...
  double arrival_sigma_per_s = 0.15;  // ... growing with the arrival time
  // Level bands of the peak aligned risk: none < low_at <= low < medium_at <= medium < high_at <= high.
  double low_at = 0.15;
  double medium_at = 0.35;
  double high_at = 0.6;
  double source_at = 0.3;  // a source flag is set at this peak aligned occupancy
};

class AnalyticPra final : public PathRiskAssociator {
 public:
  explicit AnalyticPra(const AnalyticPraParams& params = {}) : params_(params) {}
  size_t associate(const perception::Sogm& sogm, const perception::PathSet& paths,
                   std::array<PraHeads, kMaxPaths>& heads) noexcept override;
  const AnalyticPraParams& params() const { return params_; }
  double people_cylinder_m() const { return params_.agent_radius_m + params_.person_radius_m + params_.margin_m; }
  double static_cylinder_m() const { return params_.static_radius_m; }

 private:
  AnalyticPraParams params_;
};

// How likely the robot is at a keypoint at forecast step `step` when it is expected
// there `arrival_s` after the forecast's now: a Gaussian in time whose spread grows with
// the arrival time (U_aligned = U x this; shared by the analytic and learned PRAs).
float arrival_alignment(const AnalyticPraParams& params, double arrival_s, size_t step) noexcept;

// Level logits of a peak risk r: z_c = -(r - centre_c)^2 / (2 w^2) with centres in the
// middle of each band, so argmax softmax(z) is the band r falls in (shared with tests).
std::array<float, kRiskLevels> level_logits(double peak_risk, const AnalyticPraParams& params) noexcept;

}  // namespace ahead::planning
