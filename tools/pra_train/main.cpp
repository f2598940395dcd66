// bin/pra_train: trains the learned PRA (planning/LEARNED_PRA.md) on `ahead bench pra-dataset`
// files, writes its weights file and the golden vectors of the Eigen parity test, and
// evaluates given weights. Results on stdout, one-line errors on stderr (exit 2).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "planning/pra_dataset.hpp"
#include "tools/pra_train/torch_pra_net.hpp"

namespace {

using ahead::planning::PraSample;
using ahead::pra_train::PraNet;
using ahead::pra_train::PraNetForward;
using Clock = std::chrono::steady_clock;

constexpr int kExitOk = 0, kExitFailure = 1, kExitBadInput = 2;
constexpr int64_t kEvalBatch = 64;
constexpr double kCellThreshold = 0.5;  // a U cell at or above it counts as risky
// Tensor dimensions.
constexpr int64_t kKeypointDim = static_cast<int64_t>(ahead::kKeypoints);
constexpr int64_t kStepDim = static_cast<int64_t>(ahead::kSogmSteps);
constexpr int64_t kQueryDim = static_cast<int64_t>(ahead::planning::kPraQueryFeatures);
constexpr size_t kAnalyticUFeature = 5;  // query features 5..12: the analytic PRA's U row

// Bad arguments or files: the tool's one-line error, exit 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

bool is_validation(const PraSample& sample) { return sample.episode % 10 == 0; }

// What the reader does not check and training cannot take: non-finite inputs, labels
// that are not probabilities.
bool trainable(const PraSample& s) {
  auto finite = [](const auto& rows) {
    for (const auto& row : rows) {
      if (!std::all_of(row.begin(), row.end(), [](float v) { return std::isfinite(v); })) return false;
    }
    return true;
  };
  auto probabilities = [](const auto& values) {
    return std::all_of(values.begin(), values.end(), [](float v) { return v >= 0.0f && v <= 1.0f; });
  };
  for (size_t k = 0; k < s.inputs.size(); ++k) {
    const ahead::planning::PraLabel& label = s.labels[k];
    if (!finite(s.inputs[k].query) || !probabilities(label.u) ||
        !std::all_of(label.U.begin(), label.U.end(), probabilities) ||
        !std::all_of(label.sources.begin(), label.sources.end(), [](uint8_t v) { return v <= 1; })) {
      return false;
    }
  }
  return true;
}

std::vector<PraSample> read_samples(const std::vector<std::string>& paths) {
  std::vector<PraSample> all, one;
  for (const std::string& path : paths) {
    std::string error;
    if (!ahead::planning::read_pra_samples(path, false, one, error)) throw InputError(error);
    for (size_t i = 0; i < one.size(); ++i) {
      if (!trainable(one[i])) {
        throw InputError(path + ": record " + std::to_string(i) +
                         ": a non-finite query feature, or a label outside 0..1");
      }
    }
    std::move(one.begin(), one.end(), std::back_inserter(all));
  }
  if (all.empty()) throw InputError("no samples in the data files");
  return all;
}

ahead::planning::PraWeightsFile read_weights(const std::string& path) {
  ahead::planning::PraWeightsFile weights;
  std::string error;
  if (!ahead::planning::read_pra_weights(path, weights, error)) throw InputError(error);
  return weights;
}

void load_weights_from(PraNet& net, const ahead::planning::PraWeightsFile& weights, const std::string& path) {
  try {
    ahead::pra_train::load_weights(net, weights);
  } catch (const std::runtime_error& e) {
    throw InputError(path + ": " + e.what());
  }
}

// Samples as tensors, padded to the batch's most paths (path_valid marks the real ones).
struct Batch {
  torch::Tensor sogm, query, cell_x, cell_y;
  torch::Tensor path_valid;            // [B, K] float, 1 for a real path
  torch::Tensor U, u, level, sources;  // labels: [B, K, 8, 8], [B, K, 8], [B, K] int64, [B, K, 3]
};

Batch make_batch(const std::vector<const PraSample*>& samples) {
  const auto batch = static_cast<int64_t>(samples.size());
  int64_t paths = 0;
  for (const PraSample* s : samples) paths = std::max(paths, static_cast<int64_t>(s->inputs.size()));
  Batch b;
  b.sogm = torch::empty({batch, static_cast<int64_t>(ahead::kSogmChannels), kStepDim,
                         static_cast<int64_t>(ahead::kSogmCells), static_cast<int64_t>(ahead::kSogmCells)});
  b.query = torch::zeros({batch, paths, kKeypointDim, kQueryDim});
  b.cell_x = torch::zeros({batch, paths, kKeypointDim}, torch::kInt64);
  b.cell_y = torch::zeros({batch, paths, kKeypointDim}, torch::kInt64);
  b.path_valid = torch::zeros({batch, paths});
  b.U = torch::zeros({batch, paths, kKeypointDim, kStepDim});
  b.u = torch::zeros({batch, paths, kKeypointDim});
  b.level = torch::zeros({batch, paths}, torch::kInt64);
  b.sources = torch::zeros({batch, paths, static_cast<int64_t>(ahead::planning::kObstacleSources)});

  auto sogm = std::make_unique<ahead::perception::Sogm>();  // 600 kB: not on the stack
  const int64_t sogm_size = b.sogm[0].numel();
  for (int64_t i = 0; i < batch; ++i) {
    const PraSample& s = *samples[static_cast<size_t>(i)];
    ahead::planning::dense_sogm(s.sogm, *sogm);
    ahead::pra_train::copy_sogm(*sogm, b.sogm.data_ptr<float>() + i * sogm_size);
    for (size_t k = 0; k < s.inputs.size(); ++k) {
      const int64_t path = i * paths + static_cast<int64_t>(k);
      ahead::pra_train::copy_path_input(s.inputs[k], b.query.data_ptr<float>() + path * kKeypointDim * kQueryDim,
                                        b.cell_x.data_ptr<int64_t>() + path * kKeypointDim,
                                        b.cell_y.data_ptr<int64_t>() + path * kKeypointDim);
      const ahead::planning::PraLabel& label = s.labels[k];
      b.path_valid.data_ptr<float>()[path] = 1.0f;
      for (size_t l = 0; l < label.U.size(); ++l) {
        std::copy(label.U[l].begin(), label.U[l].end(),
                  b.U.data_ptr<float>() + (path * kKeypointDim + static_cast<int64_t>(l)) * kStepDim);
      }
      std::copy(label.u.begin(), label.u.end(), b.u.data_ptr<float>() + path * kKeypointDim);
      b.level.data_ptr<int64_t>()[path] = label.level;
      std::copy(label.sources.begin(), label.sources.end(),
                b.sources.data_ptr<float>() + path * static_cast<int64_t>(label.sources.size()));
    }
  }
  return b;
}

// Per path [B, K]: BCE(U) + BCE(u) + CE(level) + BCE-with-logits(sources), the BCEs on the
// logits (the same loss as on the sigmoids, without its overflow). positive_weight
// weighs the U cells' positive term (1: unweighted).
torch::Tensor path_losses(const PraNetForward& out, const Batch& b, double positive_weight) {
  namespace F = torch::nn::functional;
  const torch::Tensor U_loss = torch::binary_cross_entropy_with_logits(
                                   out.U_logits, b.U, {}, torch::full({kStepDim}, positive_weight), at::Reduction::None)
                                   .mean({-1, -2});
  const torch::Tensor u_loss =
      F::binary_cross_entropy_with_logits(out.u_logits, b.u,
                                          F::BinaryCrossEntropyWithLogitsFuncOptions().reduction(torch::kNone))
          .mean(-1);
  const torch::Tensor level_loss =
      F::cross_entropy(out.z_lvl.flatten(0, 1), b.level.flatten(), F::CrossEntropyFuncOptions().reduction(torch::kNone))
          .view_as(b.path_valid);
  const torch::Tensor source_loss =
      F::binary_cross_entropy_with_logits(out.z_obs, b.sources,
                                          F::BinaryCrossEntropyWithLogitsFuncOptions().reduction(torch::kNone))
          .mean(-1);
  return U_loss + u_loss + level_loss + source_loss;
}

// Risky cells (U >= 0.5) predicted against labelled.
struct CellCounts {
  int64_t true_positive = 0, false_positive = 0, false_negative = 0;
  void add(const torch::Tensor& predicted, const torch::Tensor& labelled) {
    true_positive += (predicted & labelled).sum().item<int64_t>();
    false_positive += (predicted & labelled.logical_not()).sum().item<int64_t>();
    false_negative += (predicted.logical_not() & labelled).sum().item<int64_t>();
  }
  double precision() const { return ratio(true_positive, true_positive + false_positive); }
  double recall() const { return ratio(true_positive, true_positive + false_negative); }
  static double ratio(int64_t num, int64_t den) {
    return den > 0 ? static_cast<double>(num) / static_cast<double>(den) : std::nan("");
  }
};

struct Figures {
  double loss = 0.0;
  double level_accuracy = 0.0;
  CellCounts cells;
};

std::string figure(double value) {
  if (std::isnan(value)) return "n/a";  // no cell predicted or labelled risky
  char text[32];
  std::snprintf(text, sizeof(text), "%.4f", value);
  return text;
}

nlohmann::json figure_json(double value) { return std::isnan(value) ? nlohmann::json() : nlohmann::json(value); }

std::vector<const PraSample*> pointers(const std::vector<PraSample>& samples) {
  std::vector<const PraSample*> out;
  for (const PraSample& s : samples) out.push_back(&s);
  return out;
}

Figures evaluate(PraNet& net, const std::vector<const PraSample*>& samples, double positive_weight) {
  torch::NoGradGuard no_grad;
  net.eval();
  Figures f;
  double loss_sum = 0.0, paths = 0.0, level_hits = 0.0;
  for (size_t first = 0; first < samples.size(); first += kEvalBatch) {
    const size_t last = std::min(samples.size(), first + kEvalBatch);
    const Batch b =
        make_batch({samples.begin() + static_cast<ptrdiff_t>(first), samples.begin() + static_cast<ptrdiff_t>(last)});
    const PraNetForward out = net.forward(b.sogm, b.query, b.cell_x, b.cell_y);
    const torch::Tensor valid = b.path_valid.to(torch::kBool);
    loss_sum += (path_losses(out, b, positive_weight) * b.path_valid).sum().item<double>();
    paths += b.path_valid.sum().item<double>();
    level_hits += ((out.z_lvl.argmax(-1) == b.level) & valid).sum().item<double>();
    const torch::Tensor cell_valid = valid.view({valid.size(0), valid.size(1), 1, 1});
    f.cells.add((out.U >= kCellThreshold) & cell_valid, (b.U >= kCellThreshold) & cell_valid);
  }
  f.loss = loss_sum / paths;
  f.level_accuracy = level_hits / paths;
  return f;
}

// The analytic PRA's U row (query features 5..12) against the labels: what the network
// has to beat.
CellCounts analytic_baseline(const std::vector<const PraSample*>& samples) {
  CellCounts counts;
  for (const PraSample* s : samples) {
    for (size_t k = 0; k < s->inputs.size(); ++k) {
      for (size_t l = 0; l < ahead::kKeypoints; ++l) {
        for (size_t j = 0; j < ahead::kSogmSteps; ++j) {
          const bool predicted = s->inputs[k].query[l][kAnalyticUFeature + j] >= kCellThreshold;
          const bool labelled = s->labels[k].U[l][j] >= kCellThreshold;
          counts.true_positive += predicted && labelled;
          counts.false_positive += predicted && !labelled;
          counts.false_negative += !predicted && labelled;
        }
      }
    }
  }
  return counts;
}

// The first `records` validation samples with the outputs of the weights in the file at
// weights_path, computed by TorchPra (float32, CPU) as the Eigen code will see them.
void write_golden(const std::string& weights_path, const std::vector<const PraSample*>& validation, size_t records,
                  const std::string& out_path) {
  if (validation.empty()) throw InputError("no validation samples (episode % 10 == 0) for the golden file");
  const ahead::planning::PraWeightsFile weights = read_weights(weights_path);
  std::optional<ahead::pra_train::TorchPra> pra;
  try {
    pra.emplace(weights);
  } catch (const std::runtime_error& e) {
    throw InputError(weights_path + ": " + e.what());
  }
  ahead::planning::PraSampleWriter writer;
  std::string error;
  if (!writer.open(out_path, true, error)) throw InputError(error);
  auto sogm = std::make_unique<ahead::perception::Sogm>();
  for (size_t i = 0; i < std::min(records, validation.size()); ++i) {
    PraSample sample = *validation[i];
    sample.outputs.resize(sample.inputs.size());
    ahead::planning::dense_sogm(sample.sogm, *sogm);
    pra->run(*sogm, sample.inputs.data(), sample.inputs.size(), sample.outputs.data());
    if (!writer.write(sample, error)) throw InputError(error);
  }
  if (!writer.close(error)) throw InputError(error);
}

// Lines to stdout and, with --log, appended to the log.
class Log {
 public:
  explicit Log(const std::string& path) {
    if (path.empty()) return;
    file_.open(path, std::ios::app);
    if (!file_) throw InputError("cannot write the log " + path);
  }
  void line(const std::string& text) {
    std::printf("%s\n", text.c_str());
    std::fflush(stdout);
    if (file_.is_open()) file_ << text << std::endl;
  }

 private:
  std::ofstream file_;
};

std::string format(const char* pattern, auto... values) {
  char text[512];
  std::snprintf(text, sizeof(text), pattern, values...);
  return text;
}

std::string figures_text(const Figures& f) {
  return "val_loss " + figure(f.loss) + " val_level_acc " + figure(f.level_accuracy) + " val_U_precision " +
         figure(f.cells.precision()) + " val_U_recall " + figure(f.cells.recall());
}

nlohmann::json figures_json(const Figures& f) {
  return {{"loss", f.loss},
          {"level_accuracy", f.level_accuracy},
          {"cell_precision", figure_json(f.cells.precision())},
          {"cell_recall", figure_json(f.cells.recall())}};
}

struct TrainOptions {
  std::vector<std::string> data;
  std::string out, golden, log;
  double minutes = 30.0;
  int epochs = 1000;
  uint64_t seed = 1;
  double lr = 1e-4;
  double weight_decay = 0.01;
  int batch = 32;
  int threads = 2;
  double positive_weight = 1.0;
};

void train(const TrainOptions& o, const std::string& command_line) {
  const std::vector<PraSample> samples = read_samples(o.data);
  std::vector<const PraSample*> training, validation;
  for (const PraSample& s : samples) (is_validation(s) ? validation : training).push_back(&s);
  if (training.empty() || validation.empty()) {
    throw InputError("the data need training and validation samples (episode % 10 == 0 validates): " +
                     std::to_string(training.size()) + " and " + std::to_string(validation.size()));
  }
  Log log(o.log);
  torch::set_num_threads(o.threads);
  torch::manual_seed(o.seed);
  PraNet net;
  torch::optim::AdamW optimizer(net.parameters(), torch::optim::AdamWOptions(o.lr).weight_decay(o.weight_decay));
  std::mt19937_64 shuffle_rng(o.seed);

  int64_t risky_cells = 0, cells = 0;
  for (const PraSample* s : training) {
    for (const auto& label : s->labels) {
      for (const auto& row : label.U) {
        for (float value : row) risky_cells += value >= kCellThreshold;
      }
      cells += static_cast<int64_t>(ahead::kKeypoints * ahead::kSogmSteps);
    }
  }
  const CellCounts baseline = analytic_baseline(validation);
  log.line("pra_train: " + command_line);
  log.line(format("samples: %zu training, %zu validation; %lld parameters", training.size(), validation.size(),
                  static_cast<long long>(ahead::planning::learned_pra_parameter_count())));
  log.line(format("U labels >= 0.5: %.2f%% of the training cells; U positive weight %g%s",
                  100.0 * static_cast<double>(risky_cells) / static_cast<double>(cells), o.positive_weight,
                  o.positive_weight == 1.0 ? " (unweighted)" : ""));
  log.line("analytic baseline (validation): U_precision " + figure(baseline.precision()) + " U_recall " +
           figure(baseline.recall()));

  const Clock::time_point start = Clock::now();
  const auto deadline =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.minutes * 60.0));
  std::optional<ahead::planning::PraWeightsFile> best;
  Figures best_figures;
  int best_epoch = 0, epochs_run = 0;
  bool out_of_time = false;
  std::vector<const PraSample*> order = training;
  for (int epoch = 1; epoch <= o.epochs && !out_of_time; ++epoch) {
    const Clock::time_point epoch_start = Clock::now();
    std::shuffle(order.begin(), order.end(), shuffle_rng);
    net.train();
    double loss_sum = 0.0, paths = 0.0;
    size_t trained = 0;
    for (size_t first = 0; first < order.size(); first += static_cast<size_t>(o.batch)) {
      if (Clock::now() >= deadline) {
        out_of_time = true;
        break;
      }
      const size_t last = std::min(order.size(), first + static_cast<size_t>(o.batch));
      const Batch b =
          make_batch({order.begin() + static_cast<ptrdiff_t>(first), order.begin() + static_cast<ptrdiff_t>(last)});
      const PraNetForward out = net.forward(b.sogm, b.query, b.cell_x, b.cell_y);
      const torch::Tensor batch_paths = b.path_valid.sum();
      const torch::Tensor loss = (path_losses(out, b, o.positive_weight) * b.path_valid).sum() / batch_paths;
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
      loss_sum += loss.item<double>() * batch_paths.item<double>();
      paths += batch_paths.item<double>();
      trained = last;
    }
    if (trained == 0) break;  // the time ran out before this epoch began
    const double train_s = std::chrono::duration<double>(Clock::now() - epoch_start).count();
    const Figures f = evaluate(net, validation, o.positive_weight);
    ++epochs_run;
    if (!best || f.loss < best_figures.loss) {
      best = ahead::pra_train::export_weights(net, "");
      best_figures = f;
      best_epoch = epoch;
    }
    const double epoch_s = std::chrono::duration<double>(Clock::now() - epoch_start).count();
    log.line(format("epoch %d%s time %.1f s train_loss %.4f ", epoch,
                    trained < order.size() ? " (partial: out of time)" : "", epoch_s, loss_sum / paths) +
             figures_text(f) + format(" train_samples_per_s %.1f", static_cast<double>(trained) / train_s));
  }
  if (!best) throw InputError(format("no training batch ran within --minutes %g", o.minutes));

  const nlohmann::json meta = {
      {"tool", "pra_train"},
      {"command", command_line},
      {"data", o.data},
      {"seed", o.seed},
      {"lr", o.lr},
      {"weight_decay", o.weight_decay},
      {"batch", o.batch},
      {"threads", o.threads},
      {"U_positive_weight", o.positive_weight},
      {"epochs_run", epochs_run},
      {"stopped_by", out_of_time ? "minutes" : "epochs"},
      {"best_epoch", best_epoch},
      {"samples", {{"train", training.size()}, {"validation", validation.size()}}},
      {"best_validation_loss", best_figures.loss},
      {"validation", figures_json(best_figures)},
      {"analytic_baseline",
       {{"cell_precision", figure_json(baseline.precision())}, {"cell_recall", figure_json(baseline.recall())}}}};
  best->meta = meta.dump(2);
  std::string error;
  if (!ahead::planning::write_pra_weights(o.out, *best, error)) throw InputError(error);
  log.line(format("best epoch %d of %d; ", best_epoch, epochs_run) + figures_text(best_figures) + "; wrote " + o.out);
  if (!o.golden.empty()) {
    write_golden(o.out, validation, 3, o.golden);
    log.line("wrote " + o.golden);
  }
}

void print_eval(const std::string& weights_path, const std::vector<std::string>& data, int threads) {
  const std::vector<PraSample> samples = read_samples(data);
  const ahead::planning::PraWeightsFile weights = read_weights(weights_path);
  torch::set_num_threads(threads);
  PraNet net;
  load_weights_from(net, weights, weights_path);
  const std::vector<const PraSample*> all = pointers(samples);
  const Figures f = evaluate(net, all, 1.0);
  const CellCounts baseline = analytic_baseline(all);
  std::printf("samples %zu\nloss %s\nlevel_accuracy %s\nU_precision %s\nU_recall %s\n", samples.size(),
              figure(f.loss).c_str(), figure(f.level_accuracy).c_str(), figure(f.cells.precision()).c_str(),
              figure(f.cells.recall()).c_str());
  std::printf("analytic_U_precision %s\nanalytic_U_recall %s\n", figure(baseline.precision()).c_str(),
              figure(baseline.recall()).c_str());
}

// The command line as typed, for the weights' metadata (arguments with spaces quoted).
std::string command_line_of(int argc, char** argv) {
  std::string text;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i) text += ' ';
    text += arg.find_first_of(" \t'\"") == std::string::npos ? arg : "'" + arg + "'";
  }
  return text;
}

// A number above 0 (or at least 0): CLI11's own checks print their range's bound, 1.8e308.
CLI::Validator number_check(bool zero_allowed) {
  return CLI::Validator(
      [zero_allowed](std::string& text) -> std::string {
        char* end = nullptr;
        const double value = std::strtod(text.c_str(), &end);
        const bool number = end != text.c_str() && *end == '\0';
        if (number && (value > 0.0 || (zero_allowed && value == 0.0))) return "";
        return (zero_allowed ? "needs a number of at least 0, not " : "needs a number above 0, not ") + text;
      },
      zero_allowed ? ">= 0" : "> 0");
}

int run(int argc, char** argv) {
  const CLI::Validator positive = number_check(false), non_negative = number_check(true);
  CLI::App app{"pra_train: trains and evaluates the learned PRA (planning/LEARNED_PRA.md)"};
  app.require_subcommand(1);
  const std::string command_line = command_line_of(argc, argv);

  TrainOptions train_options;
  CLI::App* train_command =
      app.add_subcommand("train", "Train on dataset files; write the weights (and golden vectors)");
  train_command->add_option("--data", train_options.data, "Dataset files (ahead bench pra-dataset), comma separated")
      ->required()
      ->delimiter(',');
  train_command->add_option("--out", train_options.out, "Weights file to write")->required();
  train_command->add_option("--golden", train_options.golden, "Golden file to write: the first 3 validation samples");
  train_command->add_option("--log", train_options.log, "Append the progress lines to this file");
  train_command->add_option("--minutes", train_options.minutes, "Training time limit")
      ->capture_default_str()
      ->check(positive);
  train_command->add_option("--epochs", train_options.epochs, "Epoch limit")->capture_default_str()->check(positive);
  train_command->add_option("--seed", train_options.seed, "Seed of the initialisation and the shuffle")
      ->capture_default_str();
  train_command->add_option("--lr", train_options.lr, "AdamW learning rate")->capture_default_str()->check(positive);
  train_command->add_option("--weight-decay", train_options.weight_decay, "AdamW weight decay")
      ->capture_default_str()
      ->check(non_negative);
  train_command->add_option("--batch", train_options.batch, "Samples per batch")
      ->capture_default_str()
      ->check(positive);
  train_command->add_option("--threads", train_options.threads, "Torch intra-op threads")
      ->capture_default_str()
      ->check(positive);
  train_command
      ->add_option("--positive-weight", train_options.positive_weight,
                   "Weight of the risky term of the U cells' BCE (1: unweighted)")
      ->capture_default_str()
      ->check(positive);
  train_command->callback([&] { train(train_options, command_line); });

  std::string weights_path, data_path, golden_path;
  size_t records = 3;
  CLI::App* golden_command =
      app.add_subcommand("golden", "Write golden vectors: the first validation samples and the weights' outputs");
  golden_command->add_option("--weights", weights_path, "Weights file")->required();
  golden_command->add_option("--data", data_path, "Dataset file")->required();
  golden_command->add_option("--out", golden_path, "Golden file to write")->required();
  golden_command->add_option("--records", records, "Validation samples to write")
      ->capture_default_str()
      ->check(positive);
  golden_command->callback([&] {
    const std::vector<PraSample> samples = read_samples({data_path});
    std::vector<const PraSample*> validation;
    for (const PraSample& s : samples) {
      if (is_validation(s)) validation.push_back(&s);
    }
    write_golden(weights_path, validation, records, golden_path);
  });

  int eval_threads = 2;
  CLI::App* eval_command = app.add_subcommand("eval", "Print the figures of given weights on all samples of a dataset");
  eval_command->add_option("--weights", weights_path, "Weights file")->required();
  eval_command->add_option("--data", data_path, "Dataset file")->required();
  eval_command->add_option("--threads", eval_threads, "Torch intra-op threads")->capture_default_str()->check(positive);
  eval_command->callback([&] { print_eval(weights_path, {data_path}, eval_threads); });

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitBadInput;
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const InputError& e) {
    std::fprintf(stderr, "pra_train: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {  // a bug or exhausted memory (Torch's messages run on: first line)
    const std::string what = e.what();
    std::fprintf(stderr, "pra_train: fatal: %s\n", what.substr(0, what.find('\n')).c_str());
  }
  return kExitFailure;
}
