// Training samples of the learned PRA (written by `ahead bench pra-dataset`, read by
// tools/pra_train) and its golden vectors (written by tools/pra_train, replayed by the
// parity test). Not RT.
//
// Dataset file: "AHPRADS1", u32 version (1), then records to the end of the file.
// Golden file:  "AHPRAGD1", u32 version (1), then records, each followed by the
//               network's outputs of its paths (per path: z_lvl[4] z_obs[3] u[8] U[8][8]).
// Record: u32 episode, u32 nnz, nnz x (u32 flat index, f32 value) of the SOGM's non-zero
// cells in a [3][8][96][96] layout (channel static, movable, dynamic; step; row; column;
// the static channel only at step 0: it holds for every step), u8 path count (1..5),
// per path: f32 query[8][13], i32 cell_x[8], i32 cell_y[8], and the labels from the
// simulator's true future: f32 U[8][8], f32 u[8], u8 level, u8 sources[3] (0/1).
// Little-endian, packed.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "perception/sogm.hpp"
#include "planning/learned_pra.hpp"

namespace ahead::planning {

struct PraLabel {
  std::array<std::array<float, kSogmSteps>, kKeypoints> U{};
  std::array<float, kKeypoints> u{};
  uint8_t level = 0;
  std::array<uint8_t, kObstacleSources> sources{};
};

struct PraSample {
  uint32_t episode = 0;
  std::vector<std::pair<uint32_t, float>> sogm;  // (flat index, value), non-zero cells
  std::vector<PraPathInput> inputs;              // one per path
  std::vector<PraLabel> labels;                  // one per path
  std::vector<PraNetOutput> outputs;             // golden files only
};

inline constexpr uint32_t kPraSogmFlatSize = kSogmChannels * kSogmSteps * kSogmCells * kSogmCells;

// The SOGM as the sample's sparse list, and back (origin and stamp are not kept: the
// inputs hold what the network needs of them).
void sparse_sogm(const perception::Sogm& sogm, std::vector<std::pair<uint32_t, float>>& out);
void dense_sogm(const std::vector<std::pair<uint32_t, float>>& cells, perception::Sogm& out);

class PraSampleWriter {
 public:
  // golden: the golden format (outputs written after each record).
  [[nodiscard]] bool open(const std::string& path, bool golden, std::string& error);
  [[nodiscard]] bool write(const PraSample& sample, std::string& error);
  [[nodiscard]] bool close(std::string& error);  // renames the finished file into place
  ~PraSampleWriter();

 private:
  bool write_bytes(const std::string& bytes, std::string& error);
  std::FILE* file_ = nullptr;
  std::string path_, partial_;
  bool golden_ = false;
};

// All records of a file; false with an error naming the file and the record.
[[nodiscard]] bool read_pra_samples(const std::string& path, bool golden, std::vector<PraSample>& out,
                                    std::string& error);

}  // namespace ahead::planning
