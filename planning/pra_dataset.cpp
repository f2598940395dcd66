#include "planning/pra_dataset.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace ahead::planning {

namespace {

constexpr char kDatasetMagic[8] = {'A', 'H', 'P', 'R', 'A', 'D', 'S', '1'};
constexpr char kGoldenMagic[8] = {'A', 'H', 'P', 'R', 'A', 'G', 'D', '1'};
constexpr uint32_t kVersion = 1;
constexpr size_t kPlane = kSogmCells * kSogmCells;

template <typename T>
void put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

class Reader {
 public:
  explicit Reader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  bool get(T& out) {
    if (bytes_.size() - pos_ < sizeof(T)) return false;
    std::memcpy(&out, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool done() const { return pos_ == bytes_.size(); }

 private:
  const std::string& bytes_;
  size_t pos_ = 0;
};

std::string encode(const PraSample& s, bool golden) {
  std::string out;
  put(out, s.episode);
  put(out, static_cast<uint32_t>(s.sogm.size()));
  for (const auto& [index, value] : s.sogm) {
    put(out, index);
    put(out, value);
  }
  put(out, static_cast<uint8_t>(s.inputs.size()));
  for (size_t k = 0; k < s.inputs.size(); ++k) {
    put(out, s.inputs[k].query);
    put(out, s.inputs[k].cell_x);
    put(out, s.inputs[k].cell_y);
    const PraLabel& label = s.labels[k];
    put(out, label.U);
    put(out, label.u);
    put(out, label.level);
    put(out, label.sources);
  }
  if (golden) {
    for (const PraNetOutput& o : s.outputs) {
      put(out, o.z_lvl);
      put(out, o.z_obs);
      put(out, o.u);
      put(out, o.U);
    }
  }
  return out;
}

}  // namespace

void sparse_sogm(const perception::Sogm& sogm, std::vector<std::pair<uint32_t, float>>& out) {
  out.clear();
  auto plane = [&out](const std::array<float, perception::Sogm::kCellCount>& cells, uint32_t base) {
    for (size_t i = 0; i < cells.size(); ++i) {
      if (cells[i] != 0.0f) out.emplace_back(base + static_cast<uint32_t>(i), cells[i]);
    }
  };
  plane(sogm.static_occupancy, 0);
  for (size_t j = 0; j < kSogmSteps; ++j) {
    plane(sogm.movable[j], static_cast<uint32_t>((1 * kSogmSteps + j) * kPlane));
    plane(sogm.dynamic[j], static_cast<uint32_t>((2 * kSogmSteps + j) * kPlane));
  }
}

void dense_sogm(const std::vector<std::pair<uint32_t, float>>& cells, perception::Sogm& out) {
  out.static_occupancy.fill(0.0f);
  for (auto& step : out.movable) step.fill(0.0f);
  for (auto& step : out.dynamic) step.fill(0.0f);
  for (const auto& [index, value] : cells) {
    if (index >= kPraSogmFlatSize) continue;
    const size_t channel = index / (kSogmSteps * kPlane), step = index / kPlane % kSogmSteps, cell = index % kPlane;
    if (channel == 0) {
      if (step == 0) out.static_occupancy[cell] = value;
    } else {
      (channel == 1 ? out.movable : out.dynamic)[step][cell] = value;
    }
  }
}

bool PraSampleWriter::open(const std::string& path, bool golden, std::string& error) {
  path_ = path;
  partial_ = path + ".partial";
  golden_ = golden;
  file_ = std::fopen(partial_.c_str(), "wb");
  if (!file_) {
    error = "cannot write " + partial_ + " (" + std::strerror(errno) + ")";
    return false;
  }
  std::string header(golden ? kGoldenMagic : kDatasetMagic, 8);
  put(header, kVersion);
  return write_bytes(header, error);
}

bool PraSampleWriter::write_bytes(const std::string& header, std::string& error) {
  if (std::fwrite(header.data(), 1, header.size(), file_) != header.size()) {
    error = "cannot write " + partial_ + " (" + std::strerror(errno) + ")";
    return false;
  }
  return true;
}

bool PraSampleWriter::write(const PraSample& sample, std::string& error) {
  if (sample.inputs.empty() || sample.inputs.size() > kMaxPaths || sample.labels.size() != sample.inputs.size() ||
      (golden_ && sample.outputs.size() != sample.inputs.size())) {
    error = "a sample needs 1..5 paths with a label (and an output in a golden file) each";
    return false;
  }
  return write_bytes(encode(sample, golden_), error);
}

bool PraSampleWriter::close(std::string& error) {
  if (!file_) return true;
  const bool flushed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!flushed || std::rename(partial_.c_str(), path_.c_str()) != 0) {
    error = "cannot write " + path_ + " (" + std::strerror(errno) + ")";
    std::remove(partial_.c_str());
    return false;
  }
  return true;
}

PraSampleWriter::~PraSampleWriter() {
  if (file_) {  // never closed: the run failed, leave no partial file behind
    std::fclose(file_);
    std::remove(partial_.c_str());
  }
}

bool read_pra_samples(const std::string& path, bool golden, std::vector<PraSample>& out, std::string& error) {
  out.clear();
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot open it (" + std::strerror(errno) + ")";
    return false;
  }
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) {
    error = path + ": read error";
    return false;
  }
  const std::string bytes = content.str();
  Reader r(bytes);
  char magic[8] = {};
  uint32_t version = 0;
  for (char& c : magic) (void)r.get(c);
  if (std::memcmp(magic, golden ? kGoldenMagic : kDatasetMagic, 8) != 0 || !r.get(version) || version != kVersion) {
    error =
        path + ": not a " + std::string(golden ? "golden" : "dataset") + " file of version " + std::to_string(kVersion);
    return false;
  }
  while (!r.done()) {
    PraSample s;
    uint32_t nnz = 0;
    uint8_t paths = 0;
    auto fail = [&](const char* why) {
      error = path + ": record " + std::to_string(out.size()) + ": " + why;
      out.clear();
      return false;
    };
    if (!r.get(s.episode) || !r.get(nnz)) return fail("truncated");
    if (nnz > kPraSogmFlatSize) return fail("more SOGM cells than the grid has");
    s.sogm.resize(nnz);
    for (auto& [index, value] : s.sogm) {
      if (!r.get(index) || !r.get(value)) return fail("truncated in the SOGM");
      if (index >= kPraSogmFlatSize || !std::isfinite(value)) return fail("a SOGM cell out of range");
    }
    if (!r.get(paths) || paths == 0 || paths > kMaxPaths) return fail("truncated or a path count outside 1..5");
    s.inputs.resize(paths);
    s.labels.resize(paths);
    for (size_t k = 0; k < paths; ++k) {
      PraLabel& label = s.labels[k];
      if (!r.get(s.inputs[k].query) || !r.get(s.inputs[k].cell_x) || !r.get(s.inputs[k].cell_y) || !r.get(label.U) ||
          !r.get(label.u) || !r.get(label.level) || !r.get(label.sources)) {
        return fail("truncated in a path");
      }
      if (label.level >= kRiskLevels) return fail("a level outside 0..3");
      bool valid = true;
      for (const auto& row : s.inputs[k].query) {
        for (float q : row) valid &= std::isfinite(q);
      }
      for (const auto& row : label.U) {
        for (float v : row) valid &= v >= 0.0f && v <= 1.0f;
      }
      for (float v : label.u) valid &= v >= 0.0f && v <= 1.0f;
      for (uint8_t flag : label.sources) valid &= flag <= 1;
      if (!valid) return fail("a query feature not finite, or a label outside 0..1");
    }
    if (golden) {
      s.outputs.resize(paths);
      for (PraNetOutput& o : s.outputs) {
        if (!r.get(o.z_lvl) || !r.get(o.z_obs) || !r.get(o.u) || !r.get(o.U)) return fail("truncated in an output");
      }
    }
    out.push_back(std::move(s));
  }
  return true;
}

}  // namespace ahead::planning
