// The learned PRA: its weights file (every malformed case refused with the file's name),
// the Eigen network (deterministic, allocation-free, its encoder cache independent of the
// other paths and of earlier calls, parity with the LibTorch golden vectors, whose
// encoder is dense), the compiler fields derived from its heads, and the configuration's
// choice between refusing and falling back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "perception/sogm.hpp"
#include "planning/learned_pra.hpp"
#include "planning/learned_pra_weights.hpp"
#include "planning/pra_dataset.hpp"
#include "planning/risk_compiler.hpp"
#include "rt/random.hpp"
#include "tests/support/alloc_counter.hpp"

namespace ahead::planning {
namespace {

// Weights of the right names and shapes, drawn at the scale of a trained network
// (1/sqrt(fan-in)); LayerNorm gains 1 and biases 0.
PraWeightsFile random_weights(uint64_t seed) {
  rt::Rng rng(seed);
  PraWeightsFile file;
  file.meta = R"({"test": true})";
  for (const PraTensorSpec& spec : learned_pra_tensors()) {
    NamedTensor t{spec.name, spec.dims, {}};
    size_t count = 1;
    for (uint32_t d : spec.dims) count *= d;
    const bool norm = spec.name.find(".ln") != std::string::npos || spec.name.rfind("final_ln", 0) == 0;
    const double fan_in = spec.dims.size() > 1 ? static_cast<double>(count / spec.dims[0]) : 32.0;
    for (size_t i = 0; i < count; ++i) {
      const bool gain = norm && spec.name.ends_with(".weight");
      t.values.push_back(gain ? 1.0f : (norm ? 0.0f : static_cast<float>(rng.uniform(-1.0, 1.0) / std::sqrt(fan_in))));
    }
    file.tensors.push_back(std::move(t));
  }
  return file;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("ahead_learned_pra_" + name)).string();
}

std::string write_bytes(const std::string& name, const std::string& bytes) {
  const std::string path = temp_path(name);
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// People around a fan of paths ahead of the robot (a busy, realistic forecast).
struct Scene {
  std::unique_ptr<perception::Sogm> sogm = std::make_unique<perception::Sogm>();
  perception::PathSet paths;
};
Scene busy_scene(uint64_t seed, size_t path_count = kMaxPaths) {
  rt::Rng rng(seed);
  Scene s;
  perception::TrackSet tracks;
  for (size_t t = 0; t < 12; ++t) {
    perception::Track track;
    track.position = {rng.uniform(-1.0, 4.0), rng.uniform(-3.0, 3.0)};
    track.velocity_mps = {rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)};
    track.position_var_m2 = 0.01;
    track.velocity_var_m2ps2 = 0.04;
    track.moving = t % 3 != 0;
    track.confirmed = true;
    tracks.tracks.push_back(track);
  }
  perception::SogmForecaster().forecast(tracks, nullptr, nullptr, {0, 0, 0}, 0, *s.sogm);
  for (size_t i = 0; i < 200; ++i) s.sogm->static_occupancy[static_cast<size_t>(rng.uniform(0.0, 9215.0))] = 1.0f;
  for (size_t k = 0; k < path_count; ++k) {
    perception::CandidatePath path;
    path.id = static_cast<uint8_t>(k);
    const double bearing = -1.0 + 0.5 * static_cast<double>(k);
    for (size_t l = 0; l < kKeypoints; ++l) {
      const double r = 0.4 * static_cast<double>(l + 1);
      path.keypoints[l] = {{r * std::cos(bearing), r * std::sin(bearing)}, r / 0.5, r};
    }
    s.paths.paths.push_back(path);
  }
  return s;
}

std::unique_ptr<LearnedPra> random_network(uint64_t seed = 7) {
  std::string error;
  auto pra = LearnedPra::from_weights(random_weights(seed), "random", {}, error);
  EXPECT_TRUE(pra) << error;
  return pra;
}

TEST(PraWeights, RoundTripKeepsEveryTensorAndTheMetadata) {
  const PraWeightsFile file = random_weights(1);
  const std::string path = temp_path("roundtrip.bin");
  std::string error;
  ASSERT_TRUE(write_pra_weights(path, file, error)) << error;
  PraWeightsFile back;
  ASSERT_TRUE(read_pra_weights(path, back, error)) << error;
  EXPECT_EQ(back.meta, file.meta);
  ASSERT_EQ(back.tensors.size(), file.tensors.size());
  for (size_t i = 0; i < file.tensors.size(); ++i) {
    EXPECT_EQ(back.tensors[i].name, file.tensors[i].name);
    EXPECT_EQ(back.tensors[i].dims, file.tensors[i].dims);
    EXPECT_EQ(back.tensors[i].values, file.tensors[i].values);
  }
  EXPECT_LE(std::filesystem::file_size(path), kMaxPraWeightsBytes);
  std::filesystem::remove(path);
}

TEST(PraWeights, EveryMalformedFileIsRefusedWithTheFileNameAndWhy) {
  const std::string good = serialize_pra_weights(random_weights(2));
  std::string error;
  PraWeightsFile out;
  const std::string missing = temp_path("does_not_exist.bin");
  EXPECT_FALSE(read_pra_weights(missing, out, error));
  EXPECT_NE(error.find(missing), std::string::npos) << error;
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;

  struct Case {
    const char* name;
    std::string bytes;
    const char* why;
  };
  std::string flipped = good;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x10);
  std::string magic = good;
  magic[0] = 'X';
  std::string version = good;
  version[8] = 9;
  const std::vector<Case> cases = {
      {"truncated", good.substr(0, good.size() / 3), "CRC32 mismatch"},
      {"tiny", good.substr(0, 10), "truncated"},
      {"flipped", flipped, "CRC32 mismatch"},
      {"magic", magic, "bad magic"},
      {"version", version, "format version 9"},
      {"huge", std::string(kMaxPraWeightsBytes + 1, 'A'), "more than the limit"},
  };
  for (const Case& c : cases) {
    const std::string path = write_bytes(c.name, c.bytes);
    EXPECT_FALSE(read_pra_weights(path, out, error)) << c.name;
    EXPECT_NE(error.find(path), std::string::npos) << c.name << ": " << error;
    EXPECT_NE(error.find(c.why), std::string::npos) << c.name << ": " << error;
    EXPECT_TRUE(out.tensors.empty()) << c.name << ": no partial result";
    std::filesystem::remove(path);
  }
  // Checksummed but invalid inside: a NaN, a tensor twice.
  PraWeightsFile nan = random_weights(3);
  nan.tensors[4].values[0] = std::nanf("");
  EXPECT_FALSE(parse_pra_weights(serialize_pra_weights(nan), "nan.bin", out, error));
  EXPECT_NE(error.find("non-finite"), std::string::npos) << error;
  PraWeightsFile twice = random_weights(3);
  twice.tensors.push_back(twice.tensors[0]);
  EXPECT_FALSE(parse_pra_weights(serialize_pra_weights(twice), "twice.bin", out, error));
  EXPECT_NE(error.find("appears twice"), std::string::npos) << error;
}

TEST(PraWeights, ANetworkOfOtherShapesOrTensorsIsRefusedNamingTheTensor) {
  std::string error;
  PraWeightsFile wrong_shape = random_weights(4);
  wrong_shape.tensors[2].dims = {16, 64};  // enc.mix.weight, same element count
  EXPECT_FALSE(LearnedPra::from_weights(wrong_shape, "shape.bin", {}, error));
  EXPECT_NE(error.find("shape.bin"), std::string::npos) << error;
  EXPECT_NE(error.find("'enc.mix.weight' has shape [16, 64], this network needs [32, 32]"), std::string::npos) << error;

  PraWeightsFile missing = random_weights(4);
  missing.tensors.erase(missing.tensors.begin() + 10);
  EXPECT_FALSE(LearnedPra::from_weights(missing, "missing.bin", {}, error));
  EXPECT_NE(error.find("no tensor"), std::string::npos) << error;

  PraWeightsFile extra = random_weights(4);
  extra.tensors.push_back({"dec2.ln1.weight", {32}, std::vector<float>(32, 1.0f)});
  EXPECT_FALSE(LearnedPra::from_weights(extra, "extra.bin", {}, error));
  EXPECT_NE(error.find("'dec2.ln1.weight' is not part of this network"), std::string::npos) << error;
}

TEST(LearnedPra, TheNetworkIsSmallEnoughForItsFileLimit) {
  EXPECT_EQ(learned_pra_parameter_count(), 34288u);  // LEARNED_PRA.md's table, summed by hand
  EXPECT_LT(serialize_pra_weights(random_weights(5)).size(), kMaxPraWeightsBytes);
}

TEST(LearnedPra, SameInputSameHeadsBitForBitAndNothingAllocated) {
  auto pra = random_network();
  const Scene scene = busy_scene(11);
  std::array<PraHeads, kMaxPaths> first, second;
  ASSERT_EQ(pra->associate(*scene.sogm, scene.paths, first), kMaxPaths);
  if (test::allocation_counting_supported()) test::start_counting_heap_ops();
  for (int i = 0; i < 20; ++i) ASSERT_EQ(pra->associate(*scene.sogm, scene.paths, second), kMaxPaths);
  if (test::allocation_counting_supported()) {
    const test::HeapOps ops = test::stop_counting_heap_ops();
    EXPECT_EQ(ops.allocations, 0u);
    EXPECT_EQ(ops.frees, 0u);
  }
  EXPECT_EQ(std::memcmp(first.data(), second.data(), sizeof first), 0);
  for (const PraHeads& h : first) {
    for (size_t l = 0; l < kKeypoints; ++l) {
      EXPECT_TRUE(h.u[l] > 0.0f && h.u[l] < 1.0f);
      for (float v : h.U[l]) EXPECT_TRUE(v > 0.0f && v < 1.0f);
    }
    for (float z : h.z_lvl) EXPECT_TRUE(std::isfinite(z));
  }
  // Only the cells of the windows with something in them are encoded.
  EXPECT_GT(pra->last_encoded_cells(), 0u);
  EXPECT_LT(pra->last_encoded_cells(), kPraFeatureCells / 2);
}

TEST(LearnedPra, APathsHeadsDoNotDependOnTheOtherPathsInTheCall) {
  // The encoder's cache (cells shared between windows, all-zero patches precomputed)
  // must give each path what encoding its own window alone gives.
  auto pra = random_network();
  const Scene all = busy_scene(12);
  std::array<PraHeads, kMaxPaths> together{};
  pra->associate(*all.sogm, all.paths, together);
  for (size_t k = 0; k < kMaxPaths; ++k) {
    perception::PathSet alone;
    alone.paths.push_back(all.paths.paths[k]);
    std::array<PraHeads, kMaxPaths> single{};
    pra->associate(*all.sogm, alone, single);
    for (size_t l = 0; l < kKeypoints; ++l) {
      for (size_t j = 0; j < kSogmSteps; ++j) EXPECT_FLOAT_EQ(single[0].U[l][j], together[k].U[l][j]) << k;
    }
    for (size_t c = 0; c < kRiskLevels; ++c) EXPECT_FLOAT_EQ(single[0].z_lvl[c], together[k].z_lvl[c]) << k;
  }
}

TEST(LearnedPra, ACallKeepsNothingOfThePreviousOne) {
  // The encoder's rows and stamps are reused from call to call: a network that saw
  // another forecast first must give what a fresh one gives.
  auto used = random_network(), fresh = random_network();
  const Scene first = busy_scene(21), second = busy_scene(22);
  std::array<PraHeads, kMaxPaths> a{}, b{};
  used->associate(*first.sogm, first.paths, a);
  used->associate(*second.sogm, second.paths, a);
  fresh->associate(*second.sogm, second.paths, b);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof a), 0);
}

TEST(LearnedPra, AKeypointOffTheGridAttendsToNothingAndStaysFinite) {
  auto pra = random_network();
  Scene scene = busy_scene(13, 1);
  for (auto& kp : scene.paths.paths[0].keypoints) kp.position = {40.0, -40.0};  // far outside the 11.5 m window
  std::array<PraHeads, kMaxPaths> heads{};
  ASSERT_EQ(pra->associate(*scene.sogm, scene.paths, heads), 1u);
  EXPECT_EQ(pra->last_encoded_cells(), 0u);
  for (float z : heads[0].z_lvl) EXPECT_TRUE(std::isfinite(z));
}

TEST(LearnedPra, WeightsThatOverflowGiveTheMostCautiousHeadsNotGarbage) {
  PraWeightsFile weights = random_weights(8);
  for (NamedTensor& t : weights.tensors) {
    if (t.name == "enc.patch.weight") t.values.assign(t.values.size(), 3e37f);  // finite, but overflows
  }
  std::string error;
  auto pra = LearnedPra::from_weights(weights, "overflow", {}, error);
  ASSERT_TRUE(pra) << error;
  const Scene scene = busy_scene(15);
  std::array<PraHeads, kMaxPaths> heads{};
  ASSERT_EQ(pra->associate(*scene.sogm, scene.paths, heads), kMaxPaths);
  EXPECT_GT(pra->non_finite_outputs(), 0u);
  uint64_t cautious = 0;
  for (const PraHeads& h : heads) {
    for (float z : h.z_lvl) ASSERT_TRUE(std::isfinite(z));
    bool all_ones = true;
    for (const auto& row : h.U) {
      for (float v : row) all_ones &= v == 1.0f;
    }
    cautious += all_ones && h.z_lvl == std::array<float, kRiskLevels>{0.0f, 0.0f, 0.0f, 1.0f};
  }
  EXPECT_EQ(cautious, pra->non_finite_outputs());  // exactly the paths that overflowed
}

TEST(LearnedPra, CompilerFieldsComeFromThePapersHeads) {
  Scene scene = busy_scene(14, 1);
  scene.sogm->stamp_ns = 200'000'000;  // the paths are 0.2 s older than the forecast
  PraHeads h;
  for (auto& row : h.U) row.fill(0.5f);
  h.z_obs = {3.0f, 2.0f, 0.5f};  // static scores highest, movable the higher person kind
  PraHeads analytic;             // structure at keypoint 2, step 4 only
  for (auto& row : analytic.U_source) row.fill(ObstacleSource::kStatic);  // the analytic default where U is 0
  analytic.U[2][4] = 0.9f;
  analytic.U[5][1] = 0.4f;
  analytic.U_source[5][1] = ObstacleSource::kDynamic;
  AnalyticPraParams params;
  derive_compiler_fields(*scene.sogm, scene.paths, 0, params, analytic, h);
  for (size_t l = 0; l < kKeypoints; ++l) {
    const double arrival = scene.paths.paths[0].keypoints[l].arrival_s - 0.2;
    for (size_t j = 0; j < kSogmSteps; ++j) {
      const double sigma = params.arrival_sigma_s + params.arrival_sigma_per_s * std::max(0.0, arrival);
      const double dt = 0.5 * static_cast<double>(j + 1) - arrival;
      EXPECT_NEAR(h.U_aligned[l][j], 0.5 * std::exp(-0.5 * dt * dt / (sigma * sigma)), 1e-6);
      EXPECT_EQ(h.U_source[l][j], l == 2 && j == 4 ? ObstacleSource::kStatic : ObstacleSource::kMovable) << l << j;
    }
  }
}

TEST(LearnedPra, AFailedWeightsFileRefusesOrFallsBackAsConfigured) {
  const std::string corrupt = write_bytes("corrupt.bin", serialize_pra_weights(random_weights(6)).substr(0, 999));
  PraSelection selection{PraKind::kLearned, corrupt, PraWeightsErrorPolicy::kRefuse, {}};
  std::string error, fallback;
  EXPECT_FALSE(make_path_risk_associator(selection, {}, error, fallback));
  EXPECT_NE(error.find(corrupt), std::string::npos) << error;
  EXPECT_TRUE(fallback.empty());

  selection.on_weights_error = PraWeightsErrorPolicy::kAnalytic;
  error.clear();
  auto pra = make_path_risk_associator(selection, {}, error, fallback);
  ASSERT_TRUE(pra);
  EXPECT_NE(dynamic_cast<AnalyticPra*>(pra.get()), nullptr);
  EXPECT_NE(fallback.find(corrupt), std::string::npos) << fallback;
  EXPECT_TRUE(error.empty());
  std::filesystem::remove(corrupt);

  const std::string good = temp_path("good.bin");
  ASSERT_TRUE(write_pra_weights(good, random_weights(6), error)) << error;
  selection.weights = good;
  pra = make_path_risk_associator(selection, {}, error, fallback);
  EXPECT_NE(dynamic_cast<LearnedPra*>(pra.get()), nullptr);
  EXPECT_TRUE(fallback.empty());
  std::filesystem::remove(good);
}

TEST(LearnedPra, TheCommittedWeightsLoadAndReproduceTheTrainingToolsGoldenVectors) {
  // Written by tools/pra_train with these weights (LibTorch, float32): the Eigen network
  // must give the same heads within 1e-4.
  std::string error;
  auto pra = LearnedPra::load(default_pra_weights_path(), {}, error);
  ASSERT_TRUE(pra) << error;
  std::vector<PraSample> golden;
  const std::string golden_path = AHEAD_PRA_GOLDEN;
  ASSERT_TRUE(read_pra_samples(golden_path, true, golden, error)) << error;
  ASSERT_GE(golden.size(), 3u);
  auto sogm = std::make_unique<perception::Sogm>();
  double worst = 0.0;
  for (const PraSample& s : golden) {
    dense_sogm(s.sogm, *sogm);
    std::array<PraNetOutput, kMaxPaths> out;
    pra->forward(*sogm, s.inputs.data(), s.inputs.size(), out.data());
    for (size_t k = 0; k < s.inputs.size(); ++k) {
      const PraNetOutput& want = s.outputs[k];
      auto check = [&](float got, float expected) {
        worst = std::max<double>(worst, std::fabs(got - expected));
        EXPECT_NEAR(got, expected, 1e-4);
      };
      for (size_t c = 0; c < kRiskLevels; ++c) check(out[k].z_lvl[c], want.z_lvl[c]);
      for (size_t c = 0; c < kObstacleSources; ++c) check(out[k].z_obs[c], want.z_obs[c]);
      for (size_t l = 0; l < kKeypoints; ++l) {
        check(out[k].u[l], want.u[l]);
        for (size_t j = 0; j < kSogmSteps; ++j) check(out[k].U[l][j], want.U[l][j]);
      }
    }
  }
  RecordProperty("worst_difference", std::to_string(worst));
}

}  // namespace
}  // namespace ahead::planning
