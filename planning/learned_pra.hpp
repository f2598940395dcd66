// The learned PRA of the paper (planning/LEARNED_PRA.md): a patch encoder over the SOGM
// and, per candidate path, a decoder whose keypoint queries attend to one another and,
// through path-guided sparse cross-attention, only to the feature cells within
// kPraWindowRadius of their own projection on the feature grid (the virtual cylinder).
// Heads z_lvl, z_obs, u, U; the compiler's per-cell fields (U_aligned, U_source) are
// derived from them (derive_compiler_fields). Eigen inference, RT-safe: everything is
// allocated in load(), associate() is noexcept and allocates nothing.
//
// The same network is implemented in LibTorch by tools/pra_train (training, golden
// vectors, `ahead bench pra --vs-libtorch`); the tensor list below is the contract.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "perception/sogm.hpp"
#include "perception/types.hpp"
#include "planning/learned_pra_weights.hpp"
#include "planning/pra.hpp"
#include "planning/risk_schema.hpp"

namespace ahead::planning {

// Sizes (fixed at compile time; a weights file of other sizes is refused).
inline constexpr size_t kPraDim = 32;            // d
inline constexpr size_t kPraAttentionHeads = 4;  // head dim d / 4 = 8
inline constexpr size_t kPraLayers = 2;          // M
inline constexpr size_t kPraFfnDim = 64;
inline constexpr size_t kPraPatchSteps = 2;  // SOGM steps per feature step: T' = 8 / 2 = 4
inline constexpr size_t kPraPatchCells = 4;  // SOGM cells per feature cell side: H' = W' = 96 / 4 = 24
inline constexpr size_t kPraFeatureSteps = kSogmSteps / kPraPatchSteps;
inline constexpr size_t kPraFeatureSide = kSogmCells / kPraPatchCells;
inline constexpr size_t kPraFeatureCells = kPraFeatureSteps * kPraFeatureSide * kPraFeatureSide;             // 2304
inline constexpr size_t kPraPatchInputs = kSogmChannels * kPraPatchSteps * kPraPatchCells * kPraPatchCells;  // 96
inline constexpr int32_t kPraWindowRadius = 2;  // r, in feature cells (0.48 m each)
inline constexpr size_t kPraWindowSide = 2 * kPraWindowRadius + 1;
inline constexpr size_t kPraWindowOffsets = kPraWindowSide * kPraWindowSide;     // 25
inline constexpr size_t kPraWindowCells = kPraFeatureSteps * kPraWindowOffsets;  // 100 per keypoint
// Per keypoint: x, y relative to the SOGM's centre (/ 5.76 m), arrival from the
// forecast's now (/ 4 s), arc length (/ 4 m), index (/ 7), the analytic PRA's U row (8).
inline constexpr size_t kPraQueryFeatures = 5 + kSogmSteps;

struct PraTensorSpec {
  std::string name;
  std::vector<uint32_t> dims;
};
// Every tensor of the network, in file order, with its shape (PyTorch layouts: Linear
// weight [out, in], Conv3d weight [out, in, kt, kh, kw]).
const std::vector<PraTensorSpec>& learned_pra_tensors();
size_t learned_pra_parameter_count();
// Multiply-adds of one associate() call for K paths when `encoded_cells` feature
// cells are encoded (the rest are all-zero patches, precomputed).
double learned_pra_macs(size_t paths, size_t encoded_cells);

// What the decoder of one path reads: its queries' input features and its keypoints'
// feature-grid cells (may lie outside the grid; the window is clipped).
struct PraPathInput {
  std::array<std::array<float, kPraQueryFeatures>, kKeypoints> query{};
  std::array<int32_t, kKeypoints> cell_x{}, cell_y{};
};
// From the path, the SOGM and the analytic PRA's heads of that path.
void prepare_pra_path_input(const perception::Sogm& sogm, const perception::PathSet& paths, size_t path_index,
                            const PraHeads& analytic, PraPathInput& out) noexcept;

// The network's own outputs for one path (the paper's heads).
struct PraNetOutput {
  std::array<float, kRiskLevels> z_lvl{};
  std::array<float, kObstacleSources> z_obs{};
  std::array<float, kKeypoints> u{};
  std::array<std::array<float, kSogmSteps>, kKeypoints> U{};
};

// U_aligned = U x the arrival alignment (the analytic PRA's: the same function), and
// U_source per cell: static where the analytic PRA's heads of the same path found
// structure, else the person kind (movable or dynamic) z_obs finds more likely. What the
// compiler reads beside the paper's heads.
void derive_compiler_fields(const perception::Sogm& sogm, const perception::PathSet& paths, size_t path_index,
                            const AnalyticPraParams& params, const PraHeads& analytic, PraHeads& heads) noexcept;

// Which PRA the controller runs (planning.pra.kind, planning.pra.weights,
// planning.pra.on_weights_error).
enum class PraKind : uint8_t { kAnalytic, kLearned };
enum class PraWeightsErrorPolicy : uint8_t { kRefuse, kAnalytic };
struct PraSelection {
  PraKind kind = PraKind::kAnalytic;
  std::string weights;  // "": default_pra_weights_path()
  PraWeightsErrorPolicy on_weights_error = PraWeightsErrorPolicy::kRefuse;
  // Not a parameter: set by a command that checked the weights before its episodes and
  // fell back (kind is then analytic), so that its reports say so.
  std::string fallback_reason;
};
// The weights committed with the source (planning/weights/learned_pra.bin).
std::string default_pra_weights_path();
// The selected PRA. A learned one whose weights do not load: nullptr and the error under
// kRefuse; the analytic PRA under kAnalytic, with `fallback_reason` set to the error.
std::unique_ptr<PathRiskAssociator> make_path_risk_associator(const PraSelection& selection,
                                                              const AnalyticPraParams& params, std::string& error,
                                                              std::string& fallback_reason);

class LearnedPra final : public PathRiskAssociator {
 public:
  // nullptr and a one-line error naming the file (read_pra_weights' errors, or a tensor
  // missing, of another shape, or one the network does not have).
  static std::unique_ptr<LearnedPra> load(const std::string& weights_path, const AnalyticPraParams& params,
                                          std::string& error);
  static std::unique_ptr<LearnedPra> from_weights(const PraWeightsFile& weights, const std::string& source,
                                                  const AnalyticPraParams& params, std::string& error);
  ~LearnedPra() override;

  size_t associate(const perception::Sogm& sogm, const perception::PathSet& paths,
                   std::array<PraHeads, kMaxPaths>& heads) noexcept override;
  // The network alone on prepared inputs (the parity test's entry point).
  void forward(const perception::Sogm& sogm, const PraPathInput* inputs, size_t count, PraNetOutput* outputs) noexcept;
  size_t last_encoded_cells() const noexcept;  // feature cells encoded by the last call
  // Paths whose network output was not finite (weights that overflow) and got the most
  // cautious heads instead (HIGH, U = 1).
  uint64_t non_finite_outputs() const noexcept;
  const std::string& meta() const noexcept;  // the training tool's metadata

 private:
  struct Impl;
  explicit LearnedPra(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ahead::planning
