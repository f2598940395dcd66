// Analytic PRA and the risk-schema compiler on hand-built forecasts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "perception/sogm.hpp"
#include "planning/pra.hpp"
#include "planning/risk_compiler.hpp"

namespace ahead::planning {
namespace {

// A straight path along +x from the origin, keypoints every 0.5 m, at speed_mps.
perception::PathSet straight_path(double speed_mps) {
  perception::PathSet set;
  perception::CandidatePath path;
  for (size_t l = 0; l < kKeypoints; ++l) {
    const double s = 0.5 * static_cast<double>(l + 1);
    path.keypoints[l] = {{s, 0.0}, s / speed_mps, s};
  }
  path.length_m = 4.0;
  set.paths.push_back(path);
  return set;
}

perception::Track person(double x, double y, double vx, double vy) {
  perception::Track t;
  t.position = {x, y};
  t.velocity_mps = {vx, vy};
  t.position_var_m2 = 0.0025;
  t.velocity_var_m2ps2 = 0.0025;
  t.moving = std::hypot(vx, vy) > 0.2;
  t.confirmed = true;
  return t;
}

std::unique_ptr<perception::Sogm> forecast(std::initializer_list<perception::Track> tracks) {
  perception::TrackSet set;
  for (const auto& t : tracks) set.tracks.push_back(t);
  auto sogm = std::make_unique<perception::Sogm>();
  perception::ForecastParams params;
  params.manoeuvre_sigma_mps = 0.05;  // a confident forecast for sharp test cases
  perception::SogmForecaster(params).forecast(set, nullptr, nullptr, {0, 0, 0}, 0, *sogm);
  return sogm;
}

RiskSet run(const perception::Sogm& sogm, const perception::PathSet& paths) {
  AnalyticPra pra;
  std::array<PraHeads, kMaxPaths> scratch;
  RiskSet out;
  associate_and_compile(pra, sogm, paths, pra.params(), {}, scratch, out);
  return out;
}

TEST(Pra, PersonCrossingAtTheArrivalTimeIsAHighEventOnThatSegmentAndWindow) {
  // The robot reaches x = 2 m at 2 s; a person walking +y at 1 m/s crosses x = 2 then.
  const auto sogm = forecast({person(2.0, -2.0, 0.0, 1.0)});
  const RiskSet risk = run(*sogm, straight_path(1.0));
  ASSERT_EQ(risk.paths.size(), 1u);
  const PathRisk& p = risk.paths[0];
  EXPECT_EQ(p.summary.level, RiskLevel::kHigh);
  EXPECT_TRUE(p.summary.sources[static_cast<size_t>(ObstacleSource::kDynamic)]);
  EXPECT_FALSE(p.summary.sources[static_cast<size_t>(ObstacleSource::kMovable)]);
  ASSERT_EQ(p.events.size(), 1u);
  const RiskEvent& e = p.events[0];
  EXPECT_EQ(e.level, RiskLevel::kHigh);
  EXPECT_EQ(e.source, ObstacleSource::kDynamic);
  // Keypoint 3 (x = 2.0 m) and its neighbours within the cylinder (0.5 m + the blob).
  EXPECT_LE(e.s_start, 2);
  EXPECT_GE(e.s_end, 4);
  EXPECT_GE(e.s_start, 1);
  EXPECT_LE(e.s_end, 5);
  // The person is within 0.5 m + its spread of y = 0 around t = 2 s (steps 1.5 .. 2.5 s).
  EXPECT_LE(e.t_start_s, 1.5f);
  EXPECT_GE(e.t_end_s, 2.5f);
  EXPECT_GE(e.t_start_s, 1.0f);
  EXPECT_LE(e.t_end_s, 3.0f);
  EXPECT_EQ(e.id, 1);
  // The per-keypoint risk peaks at the crossing keypoint.
  const auto& u = p.heads.u;
  EXPECT_EQ(std::max_element(u.begin(), u.end()) - u.begin(), 3);
}

TEST(Pra, TheSamePersonCrossingAfterTheRobotPassedIsNoRisk) {
  // The robot passes x = 2 m at 0.5 s (4 m/s); the person only gets there at 3 s.
  const auto sogm = forecast({person(2.0, -3.0, 0.0, 1.0)});
  const RiskSet risk = run(*sogm, straight_path(4.0));
  const PathRisk& p = risk.paths[0];
  EXPECT_TRUE(p.events.empty());
  EXPECT_LE(p.summary.level, RiskLevel::kLow);
  // The occupancy is there in U (the forecast), only not when the robot is.
  float u_max = 0;
  for (const auto& row : p.heads.U) {
    for (float v : row) u_max = std::max(u_max, v);
  }
  EXPECT_GT(u_max, 0.5f);
}

TEST(Pra, ItIsAlsoNoRiskWhenThePersonHasPassedBeforeTheRobotArrives) {
  // The person crosses x = 2 m at 0.5 s; the robot only gets there at 4 s.
  const auto sogm = forecast({person(2.0, -0.5, 0.0, 1.0)});
  const RiskSet risk = run(*sogm, straight_path(0.5));
  for (const RiskEvent& e : risk.paths[0].events) EXPECT_GT(e.s_end, 4);  // nothing near x = 2 m
}

TEST(Pra, StandingPersonOnThePathIsAMovableEventToTheHorizon) {
  const auto sogm = forecast({person(3.0, 0.1, 0.0, 0.0)});
  const RiskSet risk = run(*sogm, straight_path(1.0));
  const PathRisk& p = risk.paths[0];
  ASSERT_EQ(p.events.size(), 1u);
  const RiskEvent& e = p.events[0];
  EXPECT_EQ(e.source, ObstacleSource::kMovable);
  EXPECT_TRUE(p.summary.sources[static_cast<size_t>(ObstacleSource::kMovable)]);
  EXPECT_EQ(e.t_start, 0);
  EXPECT_EQ(e.t_end, kSogmSteps - 1);  // waiting does not help
  EXPECT_LE(e.s_start, 5);
  EXPECT_GE(e.s_end, 5);  // x = 3 m is keypoint 5
  EXPECT_NE(std::string(e.description.c_str()).find("standing person blocks"), std::string::npos);
  EXPECT_NE(std::string(e.description.c_str()).find("beyond 4.0 s"), std::string::npos);
}

TEST(Pra, WallsBesideTheRobotAreStaticRiskOnlyWhenClose) {
  auto sogm = std::make_unique<perception::Sogm>();
  sogm->origin = perception::GridWindow<perception::Sogm::kN>::centred_on(0, 0);
  // A wall along y = 0.3: not at the keypoints (structure counts only at the keypoint itself).
  for (size_t col = 0; col < perception::Sogm::kN; ++col) {
    const int32_t iy = perception::lattice_index(0.3) - sogm->origin.iy;
    sogm->static_occupancy[static_cast<size_t>(iy) * perception::Sogm::kN + col] = 1.0f;
  }
  EXPECT_TRUE(run(*sogm, straight_path(1.0)).paths[0].events.empty());
  // The same wall on the path: a static event along all of it.
  for (size_t col = 0; col < perception::Sogm::kN; ++col) {
    const int32_t iy = perception::lattice_index(0.02) - sogm->origin.iy;
    sogm->static_occupancy[static_cast<size_t>(iy) * perception::Sogm::kN + col] = 1.0f;
  }
  const RiskSet risk = run(*sogm, straight_path(1.0));
  ASSERT_FALSE(risk.paths[0].events.empty());
  EXPECT_EQ(risk.paths[0].events[0].source, ObstacleSource::kStatic);
  EXPECT_TRUE(risk.paths[0].summary.sources[0]);
}

// Compiler cases on hand-set heads.
perception::CandidatePath unit_path() { return straight_path(1.0).paths[0]; }

PraHeads heads_with(std::initializer_list<std::tuple<int, int, float>> cells,
                    ObstacleSource source = ObstacleSource::kDynamic) {
  PraHeads h;
  h.z_lvl = level_logits(0.9, {});
  for (auto [l, j, v] : cells) {
    h.U[static_cast<size_t>(l)][static_cast<size_t>(j)] = v;
    h.U_aligned[static_cast<size_t>(l)][static_cast<size_t>(j)] = v;
    h.U_source[static_cast<size_t>(l)][static_cast<size_t>(j)] = source;
  }
  return h;
}

PathRisk compile(const PraHeads& h) {
  PathRisk out;
  compile_path_risk(h, unit_path(), {}, {}, out);
  return out;
}

TEST(RiskCompiler, HysteresisGrowsFromSeedsOnly) {
  // A lone 0.4 cell is below the seed threshold: no event.
  EXPECT_TRUE(compile(heads_with({{2, 2, 0.4f}})).events.empty());
  // A seed 0.6 grows through 0.4 cells but not through 0.2.
  const PathRisk r = compile(heads_with({{2, 2, 0.6f}, {3, 2, 0.4f}, {4, 2, 0.4f}, {5, 2, 0.2f}, {2, 3, 0.3f}}));
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].s_start, 2);
  EXPECT_EQ(r.events[0].s_end, 4);
  EXPECT_EQ(r.events[0].t_start, 2);
  EXPECT_EQ(r.events[0].t_end, 3);
}

TEST(RiskCompiler, TouchingIntervalsOfOneSourceMergeOthersDoNot) {
  // Diagonal neighbours are separate 4-connected regions whose intervals touch: merged.
  const PathRisk merged = compile(heads_with({{1, 1, 0.7f}, {2, 2, 0.7f}}));
  ASSERT_EQ(merged.events.size(), 1u);
  EXPECT_EQ(merged.events[0].s_start, 1);
  EXPECT_EQ(merged.events[0].s_end, 2);
  // Far apart: two events, ids in time order.
  const PathRisk apart = compile(heads_with({{6, 5, 0.7f}, {1, 1, 0.9f}}));
  ASSERT_EQ(apart.events.size(), 2u);
  EXPECT_EQ(apart.events[0].t_start, 1);
  EXPECT_EQ(apart.events[0].id, 1);
  EXPECT_EQ(apart.events[1].id, 2);
  // Different sources never merge.
  PraHeads mixed = heads_with({{1, 1, 0.7f}});
  mixed.U[2][2] = mixed.U_aligned[2][2] = 0.7f;
  mixed.U_source[2][2] = ObstacleSource::kMovable;
  EXPECT_EQ(compile(mixed).events.size(), 2u);
}

TEST(RiskCompiler, RegionsTheRobotIsNotInAreDropped) {
  PraHeads h = heads_with({{3, 3, 0.9f}});
  h.U_aligned[3][3] = 0.1f;  // occupied, but the robot is elsewhere then
  EXPECT_TRUE(compile(h).events.empty());
}

TEST(RiskCompiler, OverflowKeepsTheMostSevereAndCountsTheRest) {
  // 16 isolated seeds (every other cell, a free cell between: no merging): 16 regions, 8 kept.
  PraHeads h;
  for (size_t l = 0; l < kKeypoints; l += 2) {
    for (size_t j = 0; j < kSogmSteps; j += 2) {
      const float v = 0.5f + 0.03f * static_cast<float>(l * kSogmSteps + j) / 8.0f;
      h.U[l][j] = h.U_aligned[l][j] = v;
    }
  }
  const PathRisk r = compile(h);
  ASSERT_EQ(r.events.size(), kMaxEventsPerPath);
  EXPECT_EQ(r.dropped_events, 16 - kMaxEventsPerPath);
  float weakest_kept = 1.0f;
  for (const RiskEvent& e : r.events) weakest_kept = std::min(weakest_kept, e.peak);
  // Every dropped region is weaker than every kept one.
  size_t stronger = 0;
  for (size_t l = 0; l < kKeypoints; l += 2) {
    for (size_t j = 0; j < kSogmSteps; j += 2) stronger += h.U[l][j] >= weakest_kept;
  }
  EXPECT_GE(stronger, kMaxEventsPerPath);
  for (size_t i = 0; i < r.events.size(); ++i) EXPECT_EQ(r.events[i].id, i + 1);
}

TEST(RiskCompiler, LevelsFollowTheDocumentedBandsAndTheSummaryIsTheSoftmaxOfTheLogits) {
  // The bands as AnalyticPraParams documents them (none < 0.15 <= low < 0.35 <= medium <
  // 0.6 <= high), written out here rather than derived from the code under test.
  const AnalyticPraParams p;
  const std::pair<double, RiskLevel> expected[] = {
      {0.0, RiskLevel::kNone},    {0.149, RiskLevel::kNone}, {0.15, RiskLevel::kLow},
      {0.3, RiskLevel::kLow},     {0.349, RiskLevel::kLow},  {0.35, RiskLevel::kMedium},
      {0.59, RiskLevel::kMedium}, {0.6, RiskLevel::kHigh},   {1.0, RiskLevel::kHigh}};
  for (const auto& [peak, level] : expected) {
    EXPECT_EQ(level_of(peak, p), level) << peak;
    const auto z = level_logits(peak, p);  // the analytic PRA's logits land in the same band
    EXPECT_EQ(static_cast<RiskLevel>(std::max_element(z.begin(), z.end()) - z.begin()), level) << peak;
  }
  // The compiler on hand-written logits: the level is the largest one, the probabilities
  // are their softmax, computed here by hand.
  PraHeads h = heads_with({});
  h.z_lvl = {0.5f, -1.0f, 2.0f, 1.0f};
  const PathRisk out = compile(h);
  EXPECT_EQ(out.summary.level, RiskLevel::kMedium);
  const double e0 = std::exp(0.5), e1 = std::exp(-1.0), e2 = std::exp(2.0), e3 = std::exp(1.0);
  const double total = e0 + e1 + e2 + e3;
  EXPECT_NEAR(out.summary.level_probability[0], e0 / total, 1e-6);
  EXPECT_NEAR(out.summary.level_probability[1], e1 / total, 1e-6);
  EXPECT_NEAR(out.summary.level_probability[2], e2 / total, 1e-6);  // 0.6103
  EXPECT_NEAR(out.summary.level_probability[3], e3 / total, 1e-6);
  h.z_lvl = {3.0f, 0.0f, 0.0f, 0.0f};
  EXPECT_EQ(compile(h).summary.level, RiskLevel::kNone);
}

TEST(RiskCompiler, DescriptionTemplate) {
  RiskEvent e;
  e.source = ObstacleSource::kDynamic;
  e.s_start = 2;
  e.s_end = 4;
  e.s_start_m = 2.1f;
  e.s_end_m = 3.4f;
  e.t_start = 1;
  e.t_end = 4;
  e.t_start_s = 1.0f;
  e.t_end_s = 2.5f;
  rt::FixedString<111> text;
  describe_event(e, text);
  EXPECT_EQ(text, "moving person crosses keypoints 3-5 (2.1-3.4 m) between 1.0 s and 2.5 s");
}

TEST(RiskCompiler, SameInputSameBits) {
  const auto sogm = forecast({person(2.0, -2.0, 0.0, 1.0), person(3.0, 0.3, 0, 0)});
  const perception::PathSet paths = straight_path(1.0);
  const RiskSet a = run(*sogm, paths), b = run(*sogm, paths);
  ASSERT_EQ(a.paths.size(), b.paths.size());
  EXPECT_EQ(std::memcmp(&a.paths[0].heads, &b.paths[0].heads, sizeof(PraHeads)), 0);
  ASSERT_EQ(a.paths[0].events.size(), b.paths[0].events.size());
  for (size_t i = 0; i < a.paths[0].events.size(); ++i) {
    EXPECT_EQ(a.paths[0].events[i].description.view(), b.paths[0].events[i].description.view());
    EXPECT_EQ(a.paths[0].events[i].t_start, b.paths[0].events[i].t_start);
  }
}

}  // namespace
}  // namespace ahead::planning
