#include "tools/pra_train/torch_pra_net.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace ahead::pra_train {

namespace {

using planning::kPraAttentionHeads;
using planning::kPraDim;

constexpr int64_t kDim = static_cast<int64_t>(kPraDim);
constexpr int64_t kHeads = static_cast<int64_t>(kPraAttentionHeads);
constexpr int64_t kHeadDim = kDim / kHeads;
constexpr int64_t kSide = static_cast<int64_t>(planning::kPraFeatureSide);
constexpr int64_t kFeatureCells = static_cast<int64_t>(planning::kPraFeatureCells);
constexpr int64_t kWindowCells = static_cast<int64_t>(planning::kPraWindowCells);
constexpr int64_t kKeypointCount = static_cast<int64_t>(kKeypoints);
constexpr int64_t kQueryFeatures = static_cast<int64_t>(planning::kPraQueryFeatures);
constexpr size_t kPlane = perception::Sogm::kCellCount;
constexpr double kLayerNormEps = 1e-5;
// Masked scores: far below any real score, yet finite, so that an all-masked window's
// softmax stays a number (its output is then zeroed).
constexpr double kMaskedScore = -1e9;

torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  return torch::nn::functional::linear(x, weight, bias);
}

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string text = "[";
  for (size_t i = 0; i < shape.size(); ++i) text += (i ? ", " : "") + std::to_string(shape[i]);
  return text + "]";
}

}  // namespace

PraNet::PraNet() {
  const int64_t ffn = static_cast<int64_t>(planning::kPraFfnDim);
  patch_ = add_affine("enc.patch",
                      {kDim, static_cast<int64_t>(kSogmChannels), static_cast<int64_t>(planning::kPraPatchSteps),
                       static_cast<int64_t>(planning::kPraPatchCells), static_cast<int64_t>(planning::kPraPatchCells)});
  mix_ = add_affine("enc.mix", {kDim, kDim});
  pos_ = add_tensor("pos", {static_cast<int64_t>(planning::kPraFeatureSteps),
                            static_cast<int64_t>(planning::kPraWindowOffsets), kDim});
  {
    // A learned embedding has no PyTorch default; ViT's N(0, 0.02) keeps it small next to F.
    torch::NoGradGuard no_grad;
    pos_.normal_(0.0, 0.02);
  }
  query_ = add_affine("query", {kDim, kQueryFeatures});
  for (size_t m = 0; m < planning::kPraLayers; ++m) {
    const std::string name = "dec" + std::to_string(m);
    DecoderLayer layer;
    layer.ln1 = add_norm(name + ".ln1");
    layer.self_attention = add_attention(name + ".sa");
    layer.ln2 = add_norm(name + ".ln2");
    layer.cross_attention = add_attention(name + ".ca");
    layer.ln3 = add_norm(name + ".ln3");
    layer.ffn_in = add_affine(name + ".ffn.1", {ffn, kDim});
    layer.ffn_out = add_affine(name + ".ffn.2", {kDim, ffn});
    layers_.push_back(layer);
  }
  final_ln_ = add_norm("final_ln");
  head_U_ = add_affine("head.U", {static_cast<int64_t>(kSogmSteps), kDim});
  head_u_ = add_affine("head.u", {1, kDim});
  head_lvl_ = add_affine("head.lvl", {static_cast<int64_t>(planning::kRiskLevels), 2 * kDim});
  head_obs_ = add_affine("head.obs", {static_cast<int64_t>(planning::kObstacleSources), 2 * kDim});

  // The contract is the list in learned_pra.cpp: a network that drifts from it is a bug.
  const auto& specs = planning::learned_pra_tensors();
  bool same = specs.size() == contract_tensors_.size();
  for (size_t i = 0; same && i < specs.size(); ++i) {
    const std::vector<int64_t> dims(specs[i].dims.begin(), specs[i].dims.end());
    same = specs[i].name == contract_tensors_[i].first && dims == contract_tensors_[i].second.sizes().vec();
  }
  if (!same) throw std::logic_error("PraNet's tensors differ from learned_pra_tensors()");

  std::vector<int64_t> t, dy, dx;
  for (int64_t step = 0; step < static_cast<int64_t>(planning::kPraFeatureSteps); ++step) {
    for (int32_t oy = -planning::kPraWindowRadius; oy <= planning::kPraWindowRadius; ++oy) {
      for (int32_t ox = -planning::kPraWindowRadius; ox <= planning::kPraWindowRadius; ++ox) {
        t.push_back(step);
        dy.push_back(oy);
        dx.push_back(ox);
      }
    }
  }
  window_t_ = register_buffer("window_t", torch::tensor(t, torch::kInt64));
  window_dy_ = register_buffer("window_dy", torch::tensor(dy, torch::kInt64));
  window_dx_ = register_buffer("window_dx", torch::tensor(dx, torch::kInt64));
}

torch::Tensor PraNet::add_tensor(const std::string& name, const std::vector<int64_t>& shape) {
  // Module names may not hold '.'; the contract name is kept beside.
  std::string module_name = name;
  std::replace(module_name.begin(), module_name.end(), '.', '_');
  torch::Tensor tensor = register_parameter(module_name, torch::empty(shape));
  contract_tensors_.emplace_back(name, tensor);
  return tensor;
}

PraNet::Affine PraNet::add_affine(const std::string& name, const std::vector<int64_t>& weight_shape) {
  // nn.Linear's and nn.Conv3d's default: weight and bias U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
  int64_t fan_in = 1;
  for (size_t i = 1; i < weight_shape.size(); ++i) fan_in *= weight_shape[i];
  const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
  const int64_t outputs = weight_shape[0];
  Affine affine{add_tensor(name + ".weight", weight_shape), add_tensor(name + ".bias", {outputs})};
  torch::NoGradGuard no_grad;
  affine.weight.uniform_(-bound, bound);
  affine.bias.uniform_(-bound, bound);
  return affine;
}

PraNet::Affine PraNet::add_norm(const std::string& name) {
  Affine norm{add_tensor(name + ".weight", {kDim}), add_tensor(name + ".bias", {kDim})};
  torch::NoGradGuard no_grad;
  norm.weight.fill_(1.0);
  norm.bias.zero_();
  return norm;
}

PraNet::Attention PraNet::add_attention(const std::string& name) {
  Attention a;
  a.q = add_affine(name + ".q", {kDim, kDim});
  a.k = add_affine(name + ".k", {kDim, kDim});
  a.v = add_affine(name + ".v", {kDim, kDim});
  a.o = add_affine(name + ".o", {kDim, kDim});
  return a;
}

// F [B, 2304, 32], row (t * 24 + gy) * 24 + gx.
torch::Tensor PraNet::encode(const torch::Tensor& sogm) const {
  const int64_t steps = static_cast<int64_t>(planning::kPraPatchSteps);
  const int64_t cells = static_cast<int64_t>(planning::kPraPatchCells);
  torch::Tensor h = torch::relu(torch::conv3d(sogm, patch_.weight, patch_.bias, {steps, cells, cells}));
  h = h.permute({0, 2, 3, 4, 1}).reshape({sogm.size(0), kFeatureCells, kDim});
  return h + torch::relu(linear(h, mix_.weight, mix_.bias));
}

// Multi-head attention before the output projection: queries [..., Lq, 32], keys_values
// [..., Lk, 32], valid (optional) [..., Lq, Lk] bool; returns [..., Lq, 32].
torch::Tensor PraNet::attend(const Attention& a, const torch::Tensor& queries, const torch::Tensor& keys_values,
                             const torch::Tensor& valid) {
  auto split_heads = [](const torch::Tensor& x) {  // [..., L, 32] -> [..., heads, L, 8]
    return x.unflatten(-1, {kHeads, kHeadDim}).transpose(-2, -3);
  };
  const torch::Tensor q = split_heads(linear(queries, a.q.weight, a.q.bias));
  const torch::Tensor k = split_heads(linear(keys_values, a.k.weight, a.k.bias));
  const torch::Tensor v = split_heads(linear(keys_values, a.v.weight, a.v.bias));
  // Broadcast products, not matmul: CPU bmm over thousands of 1 x 8 x 100 problems runs
  // them one by one and dominated training.
  torch::Tensor scores = (q.unsqueeze(-2) * k.unsqueeze(-3)).sum(-1) / std::sqrt(static_cast<double>(kHeadDim));
  if (valid.defined()) scores = scores.masked_fill(valid.logical_not().unsqueeze(-3), kMaskedScore);
  const torch::Tensor heads = (torch::softmax(scores, -1).unsqueeze(-1) * v.unsqueeze(-3)).sum(-2);
  return heads.transpose(-2, -3).flatten(-2);
}

PraNetForward PraNet::forward(const torch::Tensor& sogm, const torch::Tensor& query, const torch::Tensor& cell_x,
                              const torch::Tensor& cell_y) {
  const int64_t batch = query.size(0), paths = query.size(1);
  const torch::Tensor features = encode(sogm).reshape({batch * kFeatureCells, kDim});

  // Each keypoint's window [B, K, 8, 100]: the cells, clamped into the grid to be gathered,
  // and whether they really are in it.
  const torch::Tensor y = cell_y.unsqueeze(-1) + window_dy_;
  const torch::Tensor x = cell_x.unsqueeze(-1) + window_dx_;
  const torch::Tensor in_grid = (y >= 0) & (y < kSide) & (x >= 0) & (x < kSide);
  const torch::Tensor sample_base = (torch::arange(batch, cell_x.options()) * kFeatureCells).view({batch, 1, 1, 1});
  const torch::Tensor cell = sample_base + (window_t_ * kSide + y.clamp(0, kSide - 1)) * kSide + x.clamp(0, kSide - 1);
  const torch::Tensor window =
      features.index_select(0, cell.flatten()).view({batch, paths, kKeypointCount, kWindowCells, kDim}) +
      pos_.view({kWindowCells, kDim});
  const torch::Tensor window_valid = in_grid.unsqueeze(-2);                       // [B, K, 8, 1, 100]
  const torch::Tensor window_nonempty = in_grid.any(-1, true).to(torch::kFloat);  // [B, K, 8, 1]

  auto norm = [](const torch::Tensor& in, const Affine& ln) {
    return torch::layer_norm(in, {kDim}, ln.weight, ln.bias, kLayerNormEps);
  };
  torch::Tensor h = linear(query, query_.weight, query_.bias);  // [B, K, 8, 32]
  for (const DecoderLayer& layer : layers_) {
    const Attention& sa = layer.self_attention;
    const torch::Tensor self_in = norm(h, layer.ln1);
    h = h + linear(attend(sa, self_in, self_in, {}), sa.o.weight, sa.o.bias);

    const Attention& ca = layer.cross_attention;
    const torch::Tensor cross = attend(ca, norm(h, layer.ln2).unsqueeze(-2), window, window_valid).squeeze(-2);
    h = h + linear(cross * window_nonempty, ca.o.weight, ca.o.bias);

    const torch::Tensor hidden = torch::relu(linear(norm(h, layer.ln3), layer.ffn_in.weight, layer.ffn_in.bias));
    h = h + linear(hidden, layer.ffn_out.weight, layer.ffn_out.bias);
  }
  h = norm(h, final_ln_);

  PraNetForward out;
  out.U_logits = linear(h, head_U_.weight, head_U_.bias);
  out.u_logits = linear(h, head_u_.weight, head_u_.bias).squeeze(-1);
  out.U = torch::sigmoid(out.U_logits);
  out.u = torch::sigmoid(out.u_logits);
  const torch::Tensor pooled = torch::cat({h.mean(2), std::get<0>(h.max(2))}, -1);  // [B, K, 64]
  out.z_lvl = linear(pooled, head_lvl_.weight, head_lvl_.bias);
  out.z_obs = linear(pooled, head_obs_.weight, head_obs_.bias);
  return out;
}

void load_weights(PraNet& net, const planning::PraWeightsFile& weights) {
  for (const planning::NamedTensor& t : weights.tensors) {
    const auto& ours = net.contract_tensors();
    if (std::none_of(ours.begin(), ours.end(), [&](const auto& named) { return named.first == t.name; })) {
      throw std::runtime_error("weights: tensor " + t.name + " is not in the network");
    }
  }
  torch::NoGradGuard no_grad;
  for (const auto& [name, tensor] : net.contract_tensors()) {
    const planning::NamedTensor* stored = weights.find(name);
    if (!stored) throw std::runtime_error("weights: tensor " + name + " is missing");
    const std::vector<int64_t> dims(stored->dims.begin(), stored->dims.end());
    if (dims != tensor.sizes().vec()) {
      throw std::runtime_error("weights: tensor " + name + " is " + shape_text(dims) + ", the network's " +
                               shape_text(tensor.sizes().vec()));
    }
    // from_blob only views the file's values; copy_ takes them into the parameter.
    tensor.copy_(torch::from_blob(const_cast<float*>(stored->values.data()), dims, torch::kFloat));
  }
}

planning::PraWeightsFile export_weights(const PraNet& net, const std::string& meta) {
  planning::PraWeightsFile file;
  file.meta = meta;
  for (const auto& [name, tensor] : net.contract_tensors()) {
    const torch::Tensor values = tensor.detach().to(torch::kCPU, torch::kFloat).contiguous();
    planning::NamedTensor& out = file.tensors.emplace_back();
    out.name = name;
    for (int64_t size : values.sizes()) out.dims.push_back(static_cast<uint32_t>(size));
    out.values.assign(values.data_ptr<float>(), values.data_ptr<float>() + values.numel());
  }
  return file;
}

void copy_sogm(const perception::Sogm& sogm, float* out) {
  for (size_t j = 0; j < kSogmSteps; ++j) {
    std::memcpy(out + j * kPlane, sogm.static_occupancy.data(), kPlane * sizeof(float));
    std::memcpy(out + (kSogmSteps + j) * kPlane, sogm.movable[j].data(), kPlane * sizeof(float));
    std::memcpy(out + (2 * kSogmSteps + j) * kPlane, sogm.dynamic[j].data(), kPlane * sizeof(float));
  }
}

void copy_path_input(const planning::PraPathInput& input, float* query, int64_t* cell_x, int64_t* cell_y) {
  for (size_t l = 0; l < kKeypoints; ++l) {
    std::copy(input.query[l].begin(), input.query[l].end(), query + l * planning::kPraQueryFeatures);
    cell_x[l] = input.cell_x[l];
    cell_y[l] = input.cell_y[l];
  }
}

planning::PraNetOutput path_output(const PraNetForward& forward, int64_t b, int64_t k) {
  auto copy = [b, k](const torch::Tensor& from, float* to) {
    const torch::Tensor values = from[b][k].contiguous();
    std::copy(values.data_ptr<float>(), values.data_ptr<float>() + values.numel(), to);
  };
  planning::PraNetOutput out;
  copy(forward.z_lvl, out.z_lvl.data());
  copy(forward.z_obs, out.z_obs.data());
  copy(forward.u, out.u.data());
  const torch::Tensor U = forward.U[b][k].contiguous();
  for (size_t l = 0; l < out.U.size(); ++l) {
    std::copy_n(U.data_ptr<float>() + l * kSogmSteps, kSogmSteps, out.U[l].data());
  }
  return out;
}

TorchPra::TorchPra(const planning::PraWeightsFile& weights)
    : sogm_(torch::empty({1, static_cast<int64_t>(kSogmChannels), static_cast<int64_t>(kSogmSteps),
                          static_cast<int64_t>(kSogmCells), static_cast<int64_t>(kSogmCells)})) {
  torch::set_num_threads(1);
  load_weights(net_, weights);
  net_.eval();
}

void TorchPra::run(const perception::Sogm& sogm, const planning::PraPathInput* inputs, size_t count,
                   planning::PraNetOutput* outputs) {
  if (count == 0) return;
  torch::NoGradGuard no_grad;
  const int64_t paths = static_cast<int64_t>(count);
  copy_sogm(sogm, sogm_.data_ptr<float>());
  torch::Tensor query = torch::empty({1, paths, kKeypointCount, kQueryFeatures});
  torch::Tensor cell_x = torch::empty({1, paths, kKeypointCount}, torch::kInt64);
  torch::Tensor cell_y = torch::empty({1, paths, kKeypointCount}, torch::kInt64);
  for (size_t k = 0; k < count; ++k) {
    copy_path_input(inputs[k], query.data_ptr<float>() + k * kKeypoints * planning::kPraQueryFeatures,
                    cell_x.data_ptr<int64_t>() + k * kKeypoints, cell_y.data_ptr<int64_t>() + k * kKeypoints);
  }
  const PraNetForward forward = net_.forward(sogm_, query, cell_x, cell_y);
  for (int64_t k = 0; k < paths; ++k) outputs[k] = path_output(forward, 0, k);
}

}  // namespace ahead::pra_train
