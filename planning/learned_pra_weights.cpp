#include "planning/learned_pra_weights.hpp"

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace ahead::planning {

namespace {

constexpr char kMagic[8] = {'A', 'H', 'E', 'A', 'D', 'P', 'R', 'A'};
constexpr size_t kMaxRank = 5;

uint32_t crc32_of(const char* data, size_t size) {
  return static_cast<uint32_t>(::crc32(0L, reinterpret_cast<const Bytef*>(data), static_cast<uInt>(size)));
}

// Reads little-endian fields in order; the first failure names what was cut short.
class Reader {
 public:
  Reader(const std::string& bytes, size_t end) : bytes_(bytes), end_(end) {}
  template <typename T>
  bool read(T& out) {
    if (end_ - pos_ < sizeof(T)) return false;
    std::memcpy(&out, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool read_bytes(size_t n, std::string& out) {
    if (end_ - pos_ < n) return false;
    out.assign(bytes_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool read_floats(size_t n, std::vector<float>& out) {
    if ((end_ - pos_) / sizeof(float) < n) return false;
    out.resize(n);
    std::memcpy(out.data(), bytes_.data() + pos_, n * sizeof(float));
    pos_ += n * sizeof(float);
    return true;
  }
  size_t position() const { return pos_; }
  size_t end() const { return end_; }

 private:
  const std::string& bytes_;
  size_t end_;
  size_t pos_ = 0;
};

template <typename T>
void put(std::string& out, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  out.append(raw, sizeof(T));
}

}  // namespace

const NamedTensor* PraWeightsFile::find(const std::string& name) const {
  for (const NamedTensor& t : tensors) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

bool parse_pra_weights(const std::string& bytes, const std::string& source, PraWeightsFile& out, std::string& error) {
  out = PraWeightsFile{};
  auto fail = [&](const std::string& why) {
    error = "weights file " + source + ": " + why;
    out = PraWeightsFile{};
    return false;
  };
  if (bytes.size() > kMaxPraWeightsBytes) {
    return fail(std::to_string(bytes.size()) + " bytes, more than the limit of " + std::to_string(kMaxPraWeightsBytes));
  }
  if (bytes.size() < sizeof kMagic + 4 * sizeof(uint32_t)) {
    return fail("truncated (" + std::to_string(bytes.size()) + " bytes)");
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) return fail("not an AHead PRA weights file (bad magic)");
  Reader header(bytes, bytes.size());
  std::string magic;
  uint32_t version = 0;
  (void)header.read_bytes(sizeof kMagic, magic);
  (void)header.read(version);
  if (version != kPraWeightsFormatVersion) {
    return fail("format version " + std::to_string(version) + ", this build reads version " +
                std::to_string(kPraWeightsFormatVersion));
  }
  const size_t body_end = bytes.size() - sizeof(uint32_t);
  uint32_t stored_crc = 0;
  std::memcpy(&stored_crc, bytes.data() + body_end, sizeof stored_crc);
  // The CRC first: a corrupt file is reported as corrupt, not as whatever field the
  // damage happened to land in.
  if (crc32_of(bytes.data(), body_end) != stored_crc) return fail("CRC32 mismatch (corrupt or truncated)");
  Reader r(bytes, body_end);
  (void)r.read_bytes(sizeof kMagic, magic);
  (void)r.read(version);
  uint32_t meta_length = 0, tensor_count = 0;
  if (!r.read(meta_length) || !r.read_bytes(meta_length, out.meta)) return fail("truncated in the metadata");
  if (!r.read(tensor_count)) return fail("truncated before the tensor count");
  std::set<std::string> names;
  for (uint32_t i = 0; i < tensor_count; ++i) {
    NamedTensor t;
    uint16_t name_length = 0;
    uint8_t rank = 0;
    if (!r.read(name_length) || !r.read_bytes(name_length, t.name) || !r.read(rank)) {
      return fail("truncated in tensor " + std::to_string(i));
    }
    // Names go into error messages: printable ones only.
    const bool printable = !t.name.empty() && std::all_of(t.name.begin(), t.name.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_';
    });
    if (!printable) return fail("tensor " + std::to_string(i) + " has a name that is not [A-Za-z0-9._]+");
    if (rank == 0 || rank > kMaxRank) return fail("tensor '" + t.name + "' has rank " + std::to_string(rank));
    size_t count = 1;
    for (uint8_t d = 0; d < rank; ++d) {
      uint32_t dim = 0;
      if (!r.read(dim)) return fail("truncated in the shape of tensor '" + t.name + "'");
      if (dim == 0 || dim > kMaxPraWeightsBytes)
        return fail("tensor '" + t.name + "' has a dimension of " + std::to_string(dim));
      count *= dim;
      if (count > kMaxPraWeightsBytes) return fail("tensor '" + t.name + "' is larger than the file");
      t.dims.push_back(dim);
    }
    if (!r.read_floats(count, t.values)) return fail("truncated in the values of tensor '" + t.name + "'");
    for (float v : t.values) {
      if (!std::isfinite(v)) return fail("tensor '" + t.name + "' holds a non-finite value");
    }
    if (!names.insert(t.name).second) return fail("tensor '" + t.name + "' appears twice");
    out.tensors.push_back(std::move(t));
  }
  if (r.position() != r.end()) {
    return fail(std::to_string(r.end() - r.position()) + " bytes after the last tensor");
  }
  out.crc32 = stored_crc;
  return true;
}

bool read_pra_weights(const std::string& path, PraWeightsFile& out, std::string& error) {
  out = PraWeightsFile{};
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!ec && std::filesystem::exists(status) && !std::filesystem::is_regular_file(status)) {
    error = "weights file " + path + ": not a regular file";
    return false;
  }
  // Checked before reading: a huge file (or a device) is refused, not read into memory.
  if (const auto size = std::filesystem::file_size(path, ec); !ec && size > kMaxPraWeightsBytes) {
    error = "weights file " + path + ": " + std::to_string(size) + " bytes, more than the limit of " +
            std::to_string(kMaxPraWeightsBytes);
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "weights file " + path + ": cannot open it (" + std::strerror(errno) + ")";
    return false;
  }
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) {
    error = "weights file " + path + ": read error";
    return false;
  }
  return parse_pra_weights(content.str(), path, out, error);
}

std::string serialize_pra_weights(const PraWeightsFile& file) {
  std::string out(kMagic, sizeof kMagic);
  put<uint32_t>(out, kPraWeightsFormatVersion);
  put<uint32_t>(out, static_cast<uint32_t>(file.meta.size()));
  out += file.meta;
  put<uint32_t>(out, static_cast<uint32_t>(file.tensors.size()));
  for (const NamedTensor& t : file.tensors) {
    put<uint16_t>(out, static_cast<uint16_t>(t.name.size()));
    out += t.name;
    put<uint8_t>(out, static_cast<uint8_t>(t.dims.size()));
    for (uint32_t d : t.dims) put<uint32_t>(out, d);
    out.append(reinterpret_cast<const char*>(t.values.data()), t.values.size() * sizeof(float));
  }
  put<uint32_t>(out, crc32_of(out.data(), out.size()));
  return out;
}

bool write_pra_weights(const std::string& path, const PraWeightsFile& file, std::string& error) {
  const std::string bytes = serialize_pra_weights(file);
  // Written beside and renamed: a failed write never leaves a half file under the name.
  const std::string partial = path + ".partial";
  std::ofstream o(partial, std::ios::binary | std::ios::trunc);
  o.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  o.close();
  if (!o || std::rename(partial.c_str(), path.c_str()) != 0) {
    error = "cannot write " + path + " (" + std::strerror(errno) + ")";
    std::remove(partial.c_str());
    return false;
  }
  return true;
}

}  // namespace ahead::planning
