// The learned PRA in LibTorch (planning/LEARNED_PRA.md): the batched network that
// tools/pra_train trains, its weights file mapping, and TorchPra, the single-sample
// inference that `ahead bench pra --vs-libtorch` compares the Eigen code with. Not RT.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "perception/sogm.hpp"
#include "planning/learned_pra.hpp"
#include "planning/learned_pra_weights.hpp"

namespace ahead::pra_train {

// What one forward pass gives, per sample b and path k (padding paths included).
struct PraNetForward {
  torch::Tensor U, u;                // after the sigmoid: [B, K, 8, 8], [B, K, 8]
  torch::Tensor U_logits, u_logits;  // before it, for the losses' stable form
  torch::Tensor z_lvl, z_obs;        // logits: [B, K, 4], [B, K, 3]
};

class PraNet final : public torch::nn::Module {
 public:
  // PyTorch's default initialisation of each layer (seed it with torch::manual_seed).
  PraNet();

  // sogm [B, 3, 8, 96, 96] float (the static plane at every step), query [B, K, 8, 13]
  // float, cell_x and cell_y [B, K, 8] int64. Paths never see one another, so a batch
  // may pad its samples to the same K with any inputs.
  PraNetForward forward(const torch::Tensor& sogm, const torch::Tensor& query, const torch::Tensor& cell_x,
                        const torch::Tensor& cell_y);

  // Every parameter under its contract name, in learned_pra_tensors()' order.
  const std::vector<std::pair<std::string, torch::Tensor>>& contract_tensors() const { return contract_tensors_; }

 private:
  struct Affine {  // Linear, Conv3d or LayerNorm: weight and bias
    torch::Tensor weight, bias;
  };
  struct Attention {
    Affine q, k, v, o;
  };
  struct DecoderLayer {
    Affine ln1, ln2, ln3;
    Attention self_attention, cross_attention;
    Affine ffn_in, ffn_out;
  };

  torch::Tensor add_tensor(const std::string& name, const std::vector<int64_t>& shape);
  Affine add_affine(const std::string& name, const std::vector<int64_t>& weight_shape);
  Affine add_norm(const std::string& name);
  Attention add_attention(const std::string& name);

  torch::Tensor encode(const torch::Tensor& sogm) const;
  static torch::Tensor attend(const Attention& a, const torch::Tensor& queries, const torch::Tensor& keys_values,
                              const torch::Tensor& valid);

  std::vector<std::pair<std::string, torch::Tensor>> contract_tensors_;
  Affine patch_, mix_, query_, final_ln_, head_U_, head_u_, head_lvl_, head_obs_;
  torch::Tensor pos_;
  std::vector<DecoderLayer> layers_;
  // The 100 window cells of a keypoint, in pos' order t * 25 + (dy + 2) * 5 + (dx + 2).
  torch::Tensor window_t_, window_dy_, window_dx_;
};

// Copies the file's tensors into the network; std::runtime_error naming the tensor when
// one is missing, of another shape, or not the network's.
void load_weights(PraNet& net, const planning::PraWeightsFile& weights);
// The network's tensors, named and ordered exactly as learned_pra_tensors().
planning::PraWeightsFile export_weights(const PraNet& net, const std::string& meta);

// Input and output marshalling shared by the training tool and TorchPra.
// sogm as the [3][8][96][96] float block at `out` (the static plane at every step).
void copy_sogm(const perception::Sogm& sogm, float* out);
// One path's queries [8][13] and cells [8] at the given pointers.
void copy_path_input(const planning::PraPathInput& input, float* query, int64_t* cell_x, int64_t* cell_y);
// Sample b, path k of a forward pass (CPU float tensors) as the contract's struct.
planning::PraNetOutput path_output(const PraNetForward& forward, int64_t b, int64_t k);

// Single-sample inference, one thread (what a user would embed), for the benchmark and
// the golden vectors.
class TorchPra {
 public:
  explicit TorchPra(const planning::PraWeightsFile& weights);
  void run(const perception::Sogm& sogm, const planning::PraPathInput* inputs, size_t count,
           planning::PraNetOutput* outputs);

 private:
  PraNet net_;
  torch::Tensor sogm_;  // [1, 3, 8, 96, 96], refilled by each run
};

}  // namespace ahead::pra_train
