#include "planning/learned_pra.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <map>

namespace ahead::planning {

const std::vector<PraTensorSpec>& learned_pra_tensors() {
  static const std::vector<PraTensorSpec> tensors = [] {
    constexpr auto d = static_cast<uint32_t>(kPraDim), ffn = static_cast<uint32_t>(kPraFfnDim);
    std::vector<PraTensorSpec> t;
    auto linear = [&t](const std::string& name, uint32_t out, uint32_t in) {
      t.push_back({name + ".weight", {out, in}});
      t.push_back({name + ".bias", {out}});
    };
    auto norm = [&t](const std::string& name) {
      t.push_back({name + ".weight", {d}});
      t.push_back({name + ".bias", {d}});
    };
    t.push_back({"enc.patch.weight",
                 {d, static_cast<uint32_t>(kSogmChannels), static_cast<uint32_t>(kPraPatchSteps),
                  static_cast<uint32_t>(kPraPatchCells), static_cast<uint32_t>(kPraPatchCells)}});
    t.push_back({"enc.patch.bias", {d}});
    linear("enc.mix", d, d);
    t.push_back({"pos", {static_cast<uint32_t>(kPraFeatureSteps), static_cast<uint32_t>(kPraWindowOffsets), d}});
    linear("query", d, static_cast<uint32_t>(kPraQueryFeatures));
    for (size_t m = 0; m < kPraLayers; ++m) {
      const std::string layer = "dec" + std::to_string(m);
      norm(layer + ".ln1");
      for (const char* p : {"q", "k", "v", "o"}) linear(layer + ".sa." + p, d, d);
      norm(layer + ".ln2");
      for (const char* p : {"q", "k", "v", "o"}) linear(layer + ".ca." + p, d, d);
      norm(layer + ".ln3");
      linear(layer + ".ffn.1", ffn, d);
      linear(layer + ".ffn.2", d, ffn);
    }
    norm("final_ln");
    linear("head.U", static_cast<uint32_t>(kSogmSteps), d);
    linear("head.u", 1, d);
    linear("head.lvl", static_cast<uint32_t>(kRiskLevels), 2 * d);
    linear("head.obs", static_cast<uint32_t>(kObstacleSources), 2 * d);
    return t;
  }();
  return tensors;
}

size_t learned_pra_parameter_count() {
  size_t n = 0;
  for (const PraTensorSpec& t : learned_pra_tensors()) {
    size_t count = 1;
    for (uint32_t dim : t.dims) count *= dim;
    n += count;
  }
  return n;
}

double learned_pra_macs(size_t paths, size_t encoded_cells) {
  constexpr double d = kPraDim, L = kKeypoints;
  const double encoder = static_cast<double>(encoded_cells) * (kPraPatchInputs * d + d * d + kPraLayers * 2 * d * d);
  const double attention = 4 * L * d * d;  // q, k, v, o
  const double self = L * L * d * 2;
  const double cross = L * kPraWindowCells * d * 2 + 2 * L * d * d;  // scores and sums; q and o projections
  const double ffn = 2 * L * d * kPraFfnDim;
  const double decoder = L * kPraQueryFeatures * d + kPraLayers * (attention + self + cross + ffn) +
                         L * d * (kSogmSteps + 1) + 2 * d * (kRiskLevels + kObstacleSources);
  return encoder + static_cast<double>(paths) * decoder;
}

void prepare_pra_path_input(const perception::Sogm& sogm, const perception::PathSet& paths, size_t path_index,
                            const PraHeads& analytic, PraPathInput& out) noexcept {
  constexpr double kWindowM = kSogmCells * kSogmCellM;  // 11.52 m
  const double path_age_s = static_cast<double>(sogm.stamp_ns - paths.stamp_ns) * 1e-9;
  // The window's centre: cell (48, 48)'s lower corner.
  const double centre_x = (sogm.origin.ix + static_cast<int32_t>(kSogmCells / 2)) * kSogmCellM;
  const double centre_y = (sogm.origin.iy + static_cast<int32_t>(kSogmCells / 2)) * kSogmCellM;
  const perception::CandidatePath& path = paths.paths[path_index];
  for (size_t l = 0; l < kKeypoints; ++l) {
    const perception::Keypoint& kp = path.keypoints[l];
    auto& q = out.query[l];
    q[0] = static_cast<float>((kp.position.x_m - centre_x) / (kWindowM / 2));
    q[1] = static_cast<float>((kp.position.y_m - centre_y) / (kWindowM / 2));
    q[2] = static_cast<float>((kp.arrival_s - path_age_s) / 4.0);
    q[3] = static_cast<float>(kp.s_m / 4.0);
    q[4] = static_cast<float>(l) / static_cast<float>(kKeypoints - 1);
    for (size_t j = 0; j < kSogmSteps; ++j) q[5 + j] = analytic.U[l][j];
    const int32_t col = perception::lattice_index(kp.position.x_m) - sogm.origin.ix;
    const int32_t row = perception::lattice_index(kp.position.y_m) - sogm.origin.iy;
    out.cell_x[l] = static_cast<int32_t>(std::floor(static_cast<double>(col) / kPraPatchCells));
    out.cell_y[l] = static_cast<int32_t>(std::floor(static_cast<double>(row) / kPraPatchCells));
  }
}

void derive_compiler_fields(const perception::Sogm& sogm, const perception::PathSet& paths, size_t path_index,
                            const AnalyticPraParams& params, const PraHeads& analytic, PraHeads& heads) noexcept {
  const double path_age_s = static_cast<double>(sogm.stamp_ns - paths.stamp_ns) * 1e-9;
  const ObstacleSource people = heads.z_obs[static_cast<size_t>(ObstacleSource::kMovable)] >
                                        heads.z_obs[static_cast<size_t>(ObstacleSource::kDynamic)]
                                    ? ObstacleSource::kMovable
                                    : ObstacleSource::kDynamic;
  const perception::CandidatePath& path = paths.paths[path_index];
  for (size_t l = 0; l < kKeypoints; ++l) {
    const double arrival_s = path.keypoints[l].arrival_s - path_age_s;
    for (size_t j = 0; j < kSogmSteps; ++j) {
      heads.U_aligned[l][j] = heads.U[l][j] * arrival_alignment(params, arrival_s, j);
      // Structure where the grid has it at the keypoint; elsewhere a person, of the kind
      // z_obs finds more likely (the learned risk is mostly where the forecast has none).
      const bool wall = analytic.U[l][j] > 0.0f && analytic.U_source[l][j] == ObstacleSource::kStatic;
      heads.U_source[l][j] = wall ? ObstacleSource::kStatic : people;
    }
  }
}

namespace {

// Fixed sizes throughout: Eigen then keeps every product's workspace on the stack, and
// associate() allocates nothing.
template <int Rows, int Cols>
using Mat = Eigen::Matrix<float, Rows, Cols, (Cols == 1 && Rows != 1) ? Eigen::ColMajor : Eigen::RowMajor>;
constexpr int kD = static_cast<int>(kPraDim), kL = static_cast<int>(kKeypoints), kF = static_cast<int>(kPraFfnDim);
constexpr int kHeadDim = kD / static_cast<int>(kPraAttentionHeads);
constexpr int kChunk = 64;  // encoder rows per product (kPraFeatureCells is a multiple)
static_assert(kPraFeatureCells % kChunk == 0);
constexpr int kPatch = static_cast<int>(kPraPatchInputs);

template <int In, int Out>
struct Linear {
  Mat<In, Out> wt;  // the transposed [out, in] weight: y = x wt + b
  Mat<1, Out> b;
};
struct Norm {
  Mat<1, kD> w, b;
};
struct Attention {
  Linear<kD, kD> q, k, v, o;
};
struct DecoderLayer {
  Norm ln1, ln2, ln3;
  Attention sa, ca;
  Linear<kD, kF> ffn1;
  Linear<kF, kD> ffn2;
  // The cross-attention's key and value parts that do not depend on the SOGM: the
  // position embeddings through k and v (K = F k + pos k + b), and an all-zero patch's.
  Mat<static_cast<int>(kPraWindowCells), kD> key_of_position, value_of_position;
  Mat<1, kD> key_of_zero, value_of_zero;
};

template <int Rows>
void layer_norm(const Mat<Rows, kD>& x, const Norm& n, Mat<Rows, kD>& out) noexcept {
  for (int r = 0; r < Rows; ++r) {
    const float mean = x.row(r).mean();
    const float var = (x.row(r).array() - mean).square().mean();
    out.row(r) = ((x.row(r).array() - mean) / std::sqrt(var + 1e-5f)).matrix().cwiseProduct(n.w) + n.b;
  }
}

// softmax(scores) in place over the first n entries.
void softmax(float* scores, int n) noexcept {
  float top = scores[0];
  for (int i = 1; i < n; ++i) top = std::max(top, scores[i]);
  float sum = 0.0f;
  for (int i = 0; i < n; ++i) sum += scores[i] = std::exp(scores[i] - top);
  for (int i = 0; i < n; ++i) scores[i] /= sum;
}

bool all_finite(const PraNetOutput& o) noexcept {
  bool finite = true;
  for (float z : o.z_lvl) finite &= std::isfinite(z);
  for (float z : o.z_obs) finite &= std::isfinite(z);
  for (size_t l = 0; l < kKeypoints; ++l) {
    finite &= std::isfinite(o.u[l]);
    for (float v : o.U[l]) finite &= std::isfinite(v);
  }
  return finite;
}

// HIGH everywhere, a moving person: the planners wait or stop.
PraNetOutput most_cautious_output() noexcept {
  PraNetOutput o;
  o.z_lvl = {0.0f, 0.0f, 0.0f, 1.0f};
  o.z_obs = {-1.0f, -1.0f, 1.0f};
  o.u.fill(1.0f);
  for (auto& row : o.U) row.fill(1.0f);
  return o;
}

}  // namespace

struct LearnedPra::Impl {
  AnalyticPra analytic;
  std::string meta;
  // Weights.
  Linear<kPatch, kD> patch;
  Linear<kD, kD> mix;
  Linear<static_cast<int>(kPraQueryFeatures), kD> query;
  std::array<DecoderLayer, kPraLayers> layers;
  Norm final_ln;
  Linear<kD, static_cast<int>(kSogmSteps)> head_U;
  Linear<kD, 1> head_u;
  Linear<2 * kD, static_cast<int>(kRiskLevels)> head_lvl;
  Linear<2 * kD, static_cast<int>(kObstacleSources)> head_obs;
  // Per call: which feature cells the windows need (stamped with the call's number) and
  // where each one's encoding is (its row, or -1: an all-zero patch).
  std::array<uint32_t, kPraFeatureCells> needed_in_call{};
  std::array<int32_t, kPraFeatureCells> row_of_cell{};
  uint32_t call = 0;
  size_t encoded = 0;
  uint64_t non_finite_outputs = 0;
  std::vector<float> patches, hidden, features;             // kPraFeatureCells rows each
  std::array<std::vector<float>, kPraLayers> keys, values;  // per layer: F k + b, F v + b
  std::array<PraHeads, kMaxPaths> analytic_heads;
  std::array<PraPathInput, kMaxPaths> inputs;
  std::array<PraNetOutput, kMaxPaths> outputs;

  explicit Impl(const AnalyticPraParams& params) : analytic(params) {}
  void encode(const perception::Sogm& sogm, const PraPathInput* in, size_t count) noexcept;
  void decode(const PraPathInput& in, PraNetOutput& out) const noexcept;
};

void LearnedPra::Impl::encode(const perception::Sogm& sogm, const PraPathInput* in, size_t count) noexcept {
  if (++call == 0) {  // wrapped: forget every stamp
    needed_in_call.fill(0);
    call = 1;
  }
  constexpr auto side = static_cast<int32_t>(kPraFeatureSide);
  constexpr size_t n = kSogmCells;
  size_t rows = 0;
  for (size_t k = 0; k < count; ++k) {
    for (size_t l = 0; l < kKeypoints; ++l) {
      for (int32_t gy = in[k].cell_y[l] - kPraWindowRadius; gy <= in[k].cell_y[l] + kPraWindowRadius; ++gy) {
        for (int32_t gx = in[k].cell_x[l] - kPraWindowRadius; gx <= in[k].cell_x[l] + kPraWindowRadius; ++gx) {
          if (gx < 0 || gy < 0 || gx >= side || gy >= side) continue;
          for (size_t t = 0; t < kPraFeatureSteps; ++t) {
            const size_t f =
                (t * kPraFeatureSide + static_cast<size_t>(gy)) * kPraFeatureSide + static_cast<size_t>(gx);
            if (needed_in_call[f] == call) continue;
            needed_in_call[f] = call;
            // The patch in Conv3d's weight order: ((c * 2 + dt) * 4 + py) * 4 + px.
            float* p = patches.data() + rows * kPraPatchInputs;
            bool any = false;
            for (size_t c = 0; c < kSogmChannels; ++c) {
              for (size_t dt = 0; dt < kPraPatchSteps; ++dt) {
                const size_t step = t * kPraPatchSteps + dt;
                const float* plane = c == 0 ? sogm.static_occupancy.data()
                                            : (c == 1 ? sogm.movable[step].data() : sogm.dynamic[step].data());
                for (size_t py = 0; py < kPraPatchCells; ++py) {
                  const float* src = plane + (static_cast<size_t>(gy) * kPraPatchCells + py) * n +
                                     static_cast<size_t>(gx) * kPraPatchCells;
                  for (size_t px = 0; px < kPraPatchCells; ++px) {
                    any |= src[px] != 0.0f;
                    *p++ = src[px];
                  }
                }
              }
            }
            row_of_cell[f] = any ? static_cast<int32_t>(rows++) : -1;
          }
        }
      }
    }
  }
  encoded = rows;
  using PatchChunk = Eigen::Map<const Mat<kChunk, kPatch>>;
  using Chunk = Eigen::Map<Mat<kChunk, kD>>;
  for (size_t first = 0; first < rows; first += kChunk) {
    const PatchChunk x(patches.data() + first * kPraPatchInputs);
    Chunk h(hidden.data() + first * kPraDim), f(features.data() + first * kPraDim);
    h.noalias() = x * patch.wt;
    h = (h.rowwise() + patch.b).cwiseMax(0.0f);
    f.noalias() = h * mix.wt;
    f = (f.rowwise() + mix.b).cwiseMax(0.0f) + h;
    for (size_t m = 0; m < kPraLayers; ++m) {
      Chunk key(keys[m].data() + first * kPraDim), value(values[m].data() + first * kPraDim);
      key.noalias() = f * layers[m].ca.k.wt;
      key.rowwise() += layers[m].ca.k.b;
      value.noalias() = f * layers[m].ca.v.wt;
      value.rowwise() += layers[m].ca.v.b;
    }
  }
}

void LearnedPra::Impl::decode(const PraPathInput& in, PraNetOutput& out) const noexcept {
  const float scale = 1.0f / std::sqrt(static_cast<float>(kHeadDim));
  Mat<kL, static_cast<int>(kPraQueryFeatures)> q_in;
  for (int l = 0; l < kL; ++l) {
    for (int i = 0; i < static_cast<int>(kPraQueryFeatures); ++i) {
      q_in(l, i) = in.query[static_cast<size_t>(l)][static_cast<size_t>(i)];
    }
  }
  Mat<kL, kD> x = (q_in * query.wt).rowwise() + query.b;
  Mat<kL, kD> a, q, k, v, o;
  constexpr auto side = static_cast<int32_t>(kPraFeatureSide);
  for (const DecoderLayer& layer : layers) {
    const size_t m = static_cast<size_t>(&layer - layers.data());
    // Self-attention among the path's keypoints.
    layer_norm(x, layer.ln1, a);
    q = (a * layer.sa.q.wt).rowwise() + layer.sa.q.b;
    k = (a * layer.sa.k.wt).rowwise() + layer.sa.k.b;
    v = (a * layer.sa.v.wt).rowwise() + layer.sa.v.b;
    for (int h = 0; h < static_cast<int>(kPraAttentionHeads); ++h) {
      Mat<kL, kL> s = q.middleCols<kHeadDim>(h * kHeadDim) * k.middleCols<kHeadDim>(h * kHeadDim).transpose() * scale;
      for (int r = 0; r < kL; ++r) softmax(s.row(r).data(), kL);
      o.middleCols<kHeadDim>(h * kHeadDim) = s * v.middleCols<kHeadDim>(h * kHeadDim);
    }
    x += (o * layer.sa.o.wt).rowwise() + layer.sa.o.b;
    // Path-guided sparse cross-attention: keypoint l sees only its window's cells.
    layer_norm(x, layer.ln2, a);
    q = (a * layer.ca.q.wt).rowwise() + layer.ca.q.b;
    for (int l = 0; l < kL; ++l) {
      Mat<static_cast<int>(kPraWindowCells), kD> wk, wv;
      int cells = 0;
      const int32_t cx = in.cell_x[static_cast<size_t>(l)], cy = in.cell_y[static_cast<size_t>(l)];
      for (int t = 0; t < static_cast<int>(kPraFeatureSteps); ++t) {
        for (int32_t dy = -kPraWindowRadius; dy <= kPraWindowRadius; ++dy) {
          for (int32_t dx = -kPraWindowRadius; dx <= kPraWindowRadius; ++dx) {
            const int32_t gx = cx + dx, gy = cy + dy;
            if (gx < 0 || gy < 0 || gx >= side || gy >= side) continue;
            const size_t f = (static_cast<size_t>(t) * kPraFeatureSide + static_cast<size_t>(gy)) * kPraFeatureSide +
                             static_cast<size_t>(gx);
            const int position = t * static_cast<int>(kPraWindowOffsets) +
                                 (dy + kPraWindowRadius) * static_cast<int>(kPraWindowSide) + (dx + kPraWindowRadius);
            const int32_t row = row_of_cell[f];
            if (row < 0) {
              wk.row(cells) = layer.key_of_zero + layer.key_of_position.row(position);
              wv.row(cells) = layer.value_of_zero + layer.value_of_position.row(position);
            } else {
              wk.row(cells) = Eigen::Map<const Mat<1, kD>>(keys[m].data() + static_cast<size_t>(row) * kPraDim) +
                              layer.key_of_position.row(position);
              wv.row(cells) = Eigen::Map<const Mat<1, kD>>(values[m].data() + static_cast<size_t>(row) * kPraDim) +
                              layer.value_of_position.row(position);
            }
            ++cells;
          }
        }
      }
      if (cells == 0) {  // the keypoint is more than r outside the grid: nothing to attend to
        o.row(l).setZero();
        continue;
      }
      for (int h = 0; h < static_cast<int>(kPraAttentionHeads); ++h) {
        std::array<float, kPraWindowCells> s{};
        for (int i = 0; i < cells; ++i) {
          s[static_cast<size_t>(i)] =
              q.row(l).segment<kHeadDim>(h * kHeadDim).dot(wk.row(i).segment<kHeadDim>(h * kHeadDim)) * scale;
        }
        softmax(s.data(), cells);
        Mat<1, kHeadDim> sum = Mat<1, kHeadDim>::Zero();
        for (int i = 0; i < cells; ++i) sum += s[static_cast<size_t>(i)] * wv.row(i).segment<kHeadDim>(h * kHeadDim);
        o.row(l).segment<kHeadDim>(h * kHeadDim) = sum;
      }
    }
    x += (o * layer.ca.o.wt).rowwise() + layer.ca.o.b;
    // Feed-forward.
    layer_norm(x, layer.ln3, a);
    const Mat<kL, kF> hidden_ffn = ((a * layer.ffn1.wt).rowwise() + layer.ffn1.b).cwiseMax(0.0f);
    x += (hidden_ffn * layer.ffn2.wt).rowwise() + layer.ffn2.b;
  }
  layer_norm(x, final_ln, a);
  const Mat<kL, static_cast<int>(kSogmSteps)> U = (a * head_U.wt).rowwise() + head_U.b;
  const Mat<kL, 1> u = (a * head_u.wt).rowwise() + head_u.b;
  auto sigmoid = [](float z) { return 1.0f / (1.0f + std::exp(-z)); };
  for (size_t l = 0; l < kKeypoints; ++l) {
    out.u[l] = sigmoid(u(static_cast<int>(l), 0));
    for (size_t j = 0; j < kSogmSteps; ++j) out.U[l][j] = sigmoid(U(static_cast<int>(l), static_cast<int>(j)));
  }
  Mat<1, 2 * kD> pooled;
  pooled.leftCols<kD>() = a.colwise().mean();
  pooled.rightCols<kD>() = a.colwise().maxCoeff();
  const Mat<1, static_cast<int>(kRiskLevels)> z_lvl = pooled * head_lvl.wt + head_lvl.b;
  const Mat<1, static_cast<int>(kObstacleSources)> z_obs = pooled * head_obs.wt + head_obs.b;
  for (size_t c = 0; c < kRiskLevels; ++c) out.z_lvl[c] = z_lvl(0, static_cast<int>(c));
  for (size_t c = 0; c < kObstacleSources; ++c) out.z_obs[c] = z_obs(0, static_cast<int>(c));
}

namespace {

// Copies the named tensors into the network's fixed matrices, checking every name and
// shape against learned_pra_tensors().
class WeightLoader {
 public:
  WeightLoader(const PraWeightsFile& file, const std::string& source) : source_(source) {
    for (const NamedTensor& t : file.tensors) by_name_[t.name] = &t;
  }
  template <int In, int Out>
  void linear(const std::string& name, Linear<In, Out>& out) {
    const float* w = take(name + ".weight");
    const float* b = take(name + ".bias");
    if (!w || !b) return;
    out.wt = Eigen::Map<const Mat<Out, In>>(w).transpose();
    out.b = Eigen::Map<const Mat<1, Out>>(b);
  }
  void norm(const std::string& name, Norm& out) {
    const float* w = take(name + ".weight");
    const float* b = take(name + ".bias");
    if (!w || !b) return;
    out.w = Eigen::Map<const Mat<1, kD>>(w);
    out.b = Eigen::Map<const Mat<1, kD>>(b);
  }
  // The tensor's values once its name and shape are checked; nullptr (and the error) if not.
  const float* take(const std::string& name) {
    if (!error_.empty()) return nullptr;
    const PraTensorSpec* spec = nullptr;
    for (const PraTensorSpec& s : learned_pra_tensors()) {
      if (s.name == name) spec = &s;
    }
    const auto it = by_name_.find(name);
    if (spec == nullptr || it == by_name_.end()) {
      error_ = "weights file " + source_ + ": no tensor '" + name + "'";
      return nullptr;
    }
    if (it->second->dims != spec->dims) {
      error_ = "weights file " + source_ + ": tensor '" + name + "' has shape " + shape(it->second->dims) +
               ", this network needs " + shape(spec->dims);
      return nullptr;
    }
    taken_.push_back(name);
    return it->second->values.data();
  }
  // After every take: a tensor the network does not have is refused too (another model).
  bool finish(std::string& error) {
    if (error_.empty() && taken_.size() != by_name_.size()) {
      for (const auto& [name, tensor] : by_name_) {
        if (std::find(taken_.begin(), taken_.end(), name) == taken_.end()) {
          error_ = "weights file " + source_ + ": tensor '" + name + "' is not part of this network";
          break;
        }
      }
    }
    error = error_;
    return error_.empty();
  }

 private:
  static std::string shape(const std::vector<uint32_t>& dims) {
    std::string s = "[";
    for (size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
    return s + "]";
  }
  std::string source_;
  std::map<std::string, const NamedTensor*> by_name_;
  std::vector<std::string> taken_;
  std::string error_;
};

}  // namespace

std::unique_ptr<LearnedPra> LearnedPra::from_weights(const PraWeightsFile& weights, const std::string& source,
                                                     const AnalyticPraParams& params, std::string& error) {
  auto impl = std::make_unique<Impl>(params);
  impl->meta = weights.meta;
  WeightLoader w(weights, source);
  // enc.patch.weight [32, 3, 2, 4, 4] is a [32, 96] Linear on the patch vector.
  if (const float* patch = w.take("enc.patch.weight"))
    impl->patch.wt = Eigen::Map<const Mat<kD, kPatch>>(patch).transpose();
  if (const float* bias = w.take("enc.patch.bias")) impl->patch.b = Eigen::Map<const Mat<1, kD>>(bias);
  w.linear("enc.mix", impl->mix);
  const float* pos = w.take("pos");
  w.linear("query", impl->query);
  for (size_t m = 0; m < kPraLayers; ++m) {
    const std::string name = "dec" + std::to_string(m);
    DecoderLayer& layer = impl->layers[m];
    w.norm(name + ".ln1", layer.ln1);
    for (auto [p, lin] : {std::pair{"q", &layer.sa.q}, {"k", &layer.sa.k}, {"v", &layer.sa.v}, {"o", &layer.sa.o}}) {
      w.linear(name + ".sa." + p, *lin);
    }
    w.norm(name + ".ln2", layer.ln2);
    for (auto [p, lin] : {std::pair{"q", &layer.ca.q}, {"k", &layer.ca.k}, {"v", &layer.ca.v}, {"o", &layer.ca.o}}) {
      w.linear(name + ".ca." + p, *lin);
    }
    w.norm(name + ".ln3", layer.ln3);
    w.linear(name + ".ffn.1", layer.ffn1);
    w.linear(name + ".ffn.2", layer.ffn2);
  }
  w.norm("final_ln", impl->final_ln);
  w.linear("head.U", impl->head_U);
  w.linear("head.u", impl->head_u);
  w.linear("head.lvl", impl->head_lvl);
  w.linear("head.obs", impl->head_obs);
  if (!w.finish(error)) return nullptr;

  // What does not depend on the SOGM, once: an all-zero patch's features and keys, and
  // the position embeddings through each layer's k and v.
  const Mat<1, kD> zero_hidden = impl->patch.b.cwiseMax(0.0f);
  const Mat<1, kD> zero_features = (zero_hidden * impl->mix.wt + impl->mix.b).cwiseMax(0.0f) + zero_hidden;
  const Eigen::Map<const Mat<static_cast<int>(kPraWindowCells), kD>> positions(pos);
  for (DecoderLayer& layer : impl->layers) {
    layer.key_of_zero = zero_features * layer.ca.k.wt + layer.ca.k.b;
    layer.value_of_zero = zero_features * layer.ca.v.wt + layer.ca.v.b;
    layer.key_of_position = positions * layer.ca.k.wt;
    layer.value_of_position = positions * layer.ca.v.wt;
  }
  impl->patches.assign(kPraFeatureCells * kPraPatchInputs, 0.0f);
  impl->hidden.assign(kPraFeatureCells * kPraDim, 0.0f);
  impl->features.assign(kPraFeatureCells * kPraDim, 0.0f);
  for (size_t m = 0; m < kPraLayers; ++m) {
    impl->keys[m].assign(kPraFeatureCells * kPraDim, 0.0f);
    impl->values[m].assign(kPraFeatureCells * kPraDim, 0.0f);
  }
  return std::unique_ptr<LearnedPra>(new LearnedPra(std::move(impl)));
}

std::unique_ptr<LearnedPra> LearnedPra::load(const std::string& weights_path, const AnalyticPraParams& params,
                                             std::string& error) {
  PraWeightsFile file;
  if (!read_pra_weights(weights_path, file, error)) return nullptr;
  return from_weights(file, weights_path, params, error);
}

LearnedPra::LearnedPra(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LearnedPra::~LearnedPra() = default;

void LearnedPra::forward(const perception::Sogm& sogm, const PraPathInput* inputs, size_t count,
                         PraNetOutput* outputs) noexcept {
  impl_->encode(sogm, inputs, count);
  for (size_t k = 0; k < count; ++k) impl_->decode(inputs[k], outputs[k]);
}

size_t LearnedPra::associate(const perception::Sogm& sogm, const perception::PathSet& paths,
                             std::array<PraHeads, kMaxPaths>& heads) noexcept {
  Impl& s = *impl_;
  const size_t count = s.analytic.associate(sogm, paths, s.analytic_heads);
  for (size_t k = 0; k < count; ++k) prepare_pra_path_input(sogm, paths, k, s.analytic_heads[k], s.inputs[k]);
  forward(sogm, s.inputs.data(), count, s.outputs.data());
  for (size_t k = 0; k < count; ++k) {
    PraHeads& h = heads[k];
    h = PraHeads{};
    if (!all_finite(s.outputs[k])) {  // weights that overflow: never garbage, the most cautious heads
      ++s.non_finite_outputs;
      s.outputs[k] = most_cautious_output();
    }
    h.z_lvl = s.outputs[k].z_lvl;
    h.z_obs = s.outputs[k].z_obs;
    h.u = s.outputs[k].u;
    h.U = s.outputs[k].U;
    derive_compiler_fields(sogm, paths, k, s.analytic.params(), s.analytic_heads[k], h);
  }
  return count;
}

std::string default_pra_weights_path() { return AHEAD_PRA_DEFAULT_WEIGHTS; }

std::unique_ptr<PathRiskAssociator> make_path_risk_associator(const PraSelection& selection,
                                                              const AnalyticPraParams& params, std::string& error,
                                                              std::string& fallback_reason) {
  fallback_reason.clear();
  if (selection.kind == PraKind::kAnalytic) return std::make_unique<AnalyticPra>(params);
  const std::string path = selection.weights.empty() ? default_pra_weights_path() : selection.weights;
  std::string why;
  if (auto learned = LearnedPra::load(path, params, why)) return learned;
  if (selection.on_weights_error == PraWeightsErrorPolicy::kRefuse) {
    error = why;
    return nullptr;
  }
  fallback_reason = why;
  return std::make_unique<AnalyticPra>(params);
}

size_t LearnedPra::last_encoded_cells() const noexcept { return impl_->encoded; }
uint64_t LearnedPra::non_finite_outputs() const noexcept { return impl_->non_finite_outputs; }
const std::string& LearnedPra::meta() const noexcept { return impl_->meta; }

}  // namespace ahead::planning
