// The learned PRA's weights file: a versioned, checksummed list of named float tensors.
//
//   "AHEADPRA"                     8 bytes, magic
//   u32 format_version             kPraWeightsFormatVersion
//   u32 meta_length, meta bytes    UTF-8 text (JSON from the training tool: its command,
//                                  seed, data, final figures); not interpreted here
//   u32 tensor_count
//   per tensor: u16 name_length, name bytes, u8 rank, rank x u32 dims,
//               prod(dims) x f32 (row-major, PyTorch's layouts)
//   u32 CRC32 (zlib) of every byte before it
// All integers and floats little-endian. Read once at configuration time (not RT).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ahead::planning {

inline constexpr uint32_t kPraWeightsFormatVersion = 1;
inline constexpr size_t kMaxPraWeightsBytes = 2u << 20;  // the limit: 2 MiB

struct NamedTensor {
  std::string name;
  std::vector<uint32_t> dims;
  std::vector<float> values;  // prod(dims)
};

struct PraWeightsFile {
  std::string meta;
  uint32_t crc32 = 0;  // as read (the file's identity, e.g. in an eval's configuration)
  std::vector<NamedTensor> tensors;
  const NamedTensor* find(const std::string& name) const;
};

// false with a one-line error naming the file: missing, not a regular file, unreadable,
// bigger than kMaxPraWeightsBytes (checked before reading), truncated, bad magic, another format version, a CRC
// mismatch, trailing bytes, a non-finite value, a name outside [A-Za-z0-9._]+, duplicate names.
[[nodiscard]] bool read_pra_weights(const std::string& path, PraWeightsFile& out, std::string& error);
// The same from bytes already in memory (the fuzz target's entry point); `source`
// names them in errors.
[[nodiscard]] bool parse_pra_weights(const std::string& bytes, const std::string& source, PraWeightsFile& out,
                                     std::string& error);
std::string serialize_pra_weights(const PraWeightsFile& file);
[[nodiscard]] bool write_pra_weights(const std::string& path, const PraWeightsFile& file, std::string& error);

}  // namespace ahead::planning
