#include "planning/risk_compiler.hpp"

#include <algorithm>
#include <cmath>

namespace ahead::planning {

RiskLevel level_of(double peak_risk, const AnalyticPraParams& bands) noexcept {
  if (peak_risk >= bands.high_at) return RiskLevel::kHigh;
  if (peak_risk >= bands.medium_at) return RiskLevel::kMedium;
  if (peak_risk >= bands.low_at) return RiskLevel::kLow;
  return RiskLevel::kNone;
}

void describe_event(const RiskEvent& e, rt::FixedString<111>& out) noexcept {
  const char* who = e.source == ObstacleSource::kDynamic   ? "moving person crosses"
                    : e.source == ObstacleSource::kMovable ? "standing person blocks"
                                                           : "wall or obstacle close to";
  out.clear();
  if (e.s_start == e.s_end) {
    out.appendf("%s keypoint %u (%.1f m)", who, e.s_start + 1u, e.s_start_m);
  } else {
    out.appendf("%s keypoints %u-%u (%.1f-%.1f m)", who, e.s_start + 1u, e.s_end + 1u, e.s_start_m, e.s_end_m);
  }
  if (e.lasts()) {
    out.appendf(" from %.1f s to beyond %.1f s", e.t_start_s, e.t_end_s);
  } else {
    out.appendf(" between %.1f s and %.1f s", e.t_start_s, e.t_end_s);
  }
}

namespace {

struct Region {
  uint8_t s0 = 0, s1 = 0, t0 = 0, t1 = 0;
  float peak = 0.0f;          // of U
  float peak_aligned = 0.0f;  // of U_aligned
  std::array<float, kObstacleSources> source_mass{};
  ObstacleSource source = ObstacleSource::kDynamic;
};

bool touches(const Region& a, const Region& b) {
  return a.s0 <= b.s1 + 1 && b.s0 <= a.s1 + 1 && a.t0 <= b.t1 + 1 && b.t0 <= a.t1 + 1;
}

// More severe first: level (by aligned peak), then peak, then earlier, then nearer.
bool more_severe(const Region& a, const Region& b) {
  if (a.peak_aligned != b.peak_aligned) return a.peak_aligned > b.peak_aligned;
  if (a.peak != b.peak) return a.peak > b.peak;
  if (a.t0 != b.t0) return a.t0 < b.t0;
  return a.s0 < b.s0;
}

}  // namespace

void compile_path_risk(const PraHeads& h, const perception::CandidatePath& path, const AnalyticPraParams& bands,
                       const CompilerParams& params, PathRisk& out) noexcept {
  out.path_id = path.id;
  out.heads = h;
  // Tactical summary.
  TacticalSummary& summary = out.summary;
  float z_max = h.z_lvl[0];
  for (float z : h.z_lvl) z_max = std::max(z_max, z);
  float sum = 0.0f;
  size_t best = 0;
  for (size_t c = 0; c < kRiskLevels; ++c) {
    summary.level_probability[c] = std::exp(h.z_lvl[c] - z_max);
    sum += summary.level_probability[c];
    if (h.z_lvl[c] > h.z_lvl[best]) best = c;
  }
  for (float& p : summary.level_probability) p /= sum;
  summary.level = static_cast<RiskLevel>(best);
  for (size_t c = 0; c < kObstacleSources; ++c) summary.sources[c] = h.z_obs[c] > 0.0f;

  // Hysteresis segmentation over (keypoint, step), 4-connected.
  constexpr size_t L = kKeypoints, T = kSogmSteps;
  std::array<std::array<uint8_t, T>, L> label{};  // 0: unvisited
  std::array<Region, L * T> regions{};
  size_t region_count = 0;
  std::array<uint8_t, L * T * 2> stack{};
  for (size_t l0 = 0; l0 < L; ++l0) {
    for (size_t j0 = 0; j0 < T; ++j0) {
      if (label[l0][j0] || h.U[l0][j0] < params.seed_at) continue;
      Region& r = regions[region_count++];
      r = Region{static_cast<uint8_t>(l0), static_cast<uint8_t>(l0), static_cast<uint8_t>(j0),
                 static_cast<uint8_t>(j0)};
      size_t top = 0;
      stack[top++] = static_cast<uint8_t>(l0);
      stack[top++] = static_cast<uint8_t>(j0);
      label[l0][j0] = 1;
      while (top > 0) {
        const size_t j = stack[--top], l = stack[--top];
        r.s0 = std::min<uint8_t>(r.s0, static_cast<uint8_t>(l));
        r.s1 = std::max<uint8_t>(r.s1, static_cast<uint8_t>(l));
        r.t0 = std::min<uint8_t>(r.t0, static_cast<uint8_t>(j));
        r.t1 = std::max<uint8_t>(r.t1, static_cast<uint8_t>(j));
        r.peak = std::max(r.peak, h.U[l][j]);
        r.peak_aligned = std::max(r.peak_aligned, h.U_aligned[l][j]);
        r.source_mass[static_cast<size_t>(h.U_source[l][j])] += h.U[l][j];
        const int dl[4] = {-1, 1, 0, 0}, dj[4] = {0, 0, -1, 1};
        for (int n = 0; n < 4; ++n) {
          const int nl = static_cast<int>(l) + dl[n], nj = static_cast<int>(j) + dj[n];
          if (nl < 0 || nj < 0 || nl >= static_cast<int>(L) || nj >= static_cast<int>(T)) continue;
          if (label[static_cast<size_t>(nl)][static_cast<size_t>(nj)] ||
              h.U[static_cast<size_t>(nl)][static_cast<size_t>(nj)] < params.grow_at) {
            continue;
          }
          label[static_cast<size_t>(nl)][static_cast<size_t>(nj)] = 1;
          stack[top++] = static_cast<uint8_t>(nl);
          stack[top++] = static_cast<uint8_t>(nj);
        }
      }
      size_t dominant = 0;
      for (size_t c = 1; c < kObstacleSources; ++c) {
        if (r.source_mass[c] > r.source_mass[dominant]) dominant = c;
      }
      r.source = static_cast<ObstacleSource>(dominant);
    }
  }
  // Interval merging: regions of one source whose intervals overlap or touch.
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t a = 0; a < region_count && !merged; ++a) {
      for (size_t b = a + 1; b < region_count && !merged; ++b) {
        if (regions[a].source != regions[b].source || !touches(regions[a], regions[b])) continue;
        Region& r = regions[a];
        const Region& o = regions[b];
        r.s0 = std::min(r.s0, o.s0);
        r.s1 = std::max(r.s1, o.s1);
        r.t0 = std::min(r.t0, o.t0);
        r.t1 = std::max(r.t1, o.t1);
        r.peak = std::max(r.peak, o.peak);
        r.peak_aligned = std::max(r.peak_aligned, o.peak_aligned);
        regions[b] = regions[--region_count];
        merged = true;
      }
    }
  }
  // Relevance, capacity (most severe kept), then ids in time order.
  size_t relevant = 0;
  for (size_t i = 0; i < region_count; ++i) {
    if (regions[i].peak_aligned >= params.relevant_at) regions[relevant++] = regions[i];
  }
  std::sort(regions.begin(), regions.begin() + static_cast<long>(relevant), more_severe);
  const size_t kept = std::min(relevant, kMaxEventsPerPath);
  out.dropped_events = static_cast<uint16_t>(relevant - kept);
  std::sort(regions.begin(), regions.begin() + static_cast<long>(kept),
            [](const Region& a, const Region& b) { return a.t0 != b.t0 ? a.t0 < b.t0 : a.s0 < b.s0; });
  out.events.clear();
  for (size_t i = 0; i < kept; ++i) {
    const Region& r = regions[i];
    RiskEvent e;
    e.id = static_cast<uint8_t>(i + 1);
    e.level = level_of(r.peak_aligned, bands);
    e.source = r.source;
    e.t_start = r.t0;
    e.t_end = r.t1;
    e.t_start_s = static_cast<float>(perception::Sogm::step_time_s(r.t0));
    e.t_end_s = static_cast<float>(perception::Sogm::step_time_s(r.t1));
    e.s_start = r.s0;
    e.s_end = r.s1;
    e.s_start_m = static_cast<float>(path.keypoints[r.s0].s_m);
    e.s_end_m = static_cast<float>(path.keypoints[r.s1].s_m);
    e.peak = r.peak;
    describe_event(e, e.description);
    out.events.push_back(e);
  }
}

void associate_and_compile(PathRiskAssociator& pra, const perception::Sogm& sogm, const perception::PathSet& paths,
                           const AnalyticPraParams& bands, const CompilerParams& params,
                           std::array<PraHeads, kMaxPaths>& scratch, RiskSet& out) noexcept {
  const size_t n = pra.associate(sogm, paths, scratch);
  out.stamp_ns = sogm.stamp_ns;
  out.frame_sequence = paths.frame_sequence;
  out.paths.clear();
  for (size_t k = 0; k < n; ++k) {
    PathRisk risk;
    compile_path_risk(scratch[k], paths.paths[k], bands, params, risk);
    out.paths.push_back(risk);
  }
}

}  // namespace ahead::planning
