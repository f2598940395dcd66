#include "firmware_like/mcap.hpp"

#include <sys/stat.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <optional>
#include <unordered_map>

namespace ahead::mcap {
namespace {

constexpr size_t kRecordHeaderBytes = 1 + 8;                    // opcode u8 + content length u64
constexpr size_t kFooterPrefixBytes = kRecordHeaderBytes + 16;  // what the summary CRC covers of the Footer

uint32_t crc32_update(uint32_t crc, const uint8_t* data, size_t size) {
  while (size > 0) {  // zlib takes uInt lengths
    const auto piece = static_cast<uInt>(std::min<size_t>(size, size_t{1} << 30));
    crc = static_cast<uint32_t>(::crc32(crc, data, piece));
    data += piece;
    size -= piece;
  }
  return crc;
}

std::string errno_text() { return std::strerror(errno); }

// --- encoding: appends little-endian fields to a byte buffer ---

template <typename T>
void put(std::vector<uint8_t>& out, T value) {
  for (size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<uint8_t>(static_cast<uint64_t>(value) >> (8 * i)));
}
void put_bytes(std::vector<uint8_t>& out, std::string_view bytes) { out.insert(out.end(), bytes.begin(), bytes.end()); }
void put_string(std::vector<uint8_t>& out, std::string_view text) {
  put<uint32_t>(out, static_cast<uint32_t>(text.size()));
  put_bytes(out, text);
}
// Length prefixes are written as placeholders and patched once the content is known.
size_t begin_length(std::vector<uint8_t>& out, size_t prefix_bytes) {
  const size_t at = out.size();
  out.insert(out.end(), prefix_bytes, 0);
  return at;
}
void end_length(std::vector<uint8_t>& out, size_t at, size_t prefix_bytes) {
  const uint64_t length = out.size() - at - prefix_bytes;
  for (size_t i = 0; i < prefix_bytes; ++i) out[at + i] = static_cast<uint8_t>(length >> (8 * i));
}
size_t begin_record(std::vector<uint8_t>& out, Opcode opcode) {
  out.push_back(static_cast<uint8_t>(opcode));
  return begin_length(out, 8);
}
void end_record(std::vector<uint8_t>& out, size_t at) { end_length(out, at, 8); }

void put_schema(std::vector<uint8_t>& out, const Schema& schema) {
  const size_t at = begin_record(out, Opcode::kSchema);
  put<uint16_t>(out, schema.id);
  put_string(out, schema.name);
  put_string(out, schema.encoding);
  put_string(out, schema.data);  // bytes with a u32 length: the same layout as a string
  end_record(out, at);
}

void put_channel(std::vector<uint8_t>& out, const Channel& channel) {
  const size_t at = begin_record(out, Opcode::kChannel);
  put<uint16_t>(out, channel.id);
  put<uint16_t>(out, channel.schema_id);
  put_string(out, channel.topic);
  put_string(out, channel.message_encoding);
  const size_t map_at = begin_length(out, 4);
  for (const auto& [key, value] : channel.metadata) {
    put_string(out, key);
    put_string(out, value);
  }
  end_length(out, map_at, 4);
  end_record(out, at);
}

// --- decoding: bounds-checked reads; a read past the end clears ok instead ---

struct Cursor {
  const uint8_t* data = nullptr;
  size_t size = 0;
  size_t pos = 0;
  bool ok = true;

  template <typename T>
  T get() {
    if (!ok || size - pos < sizeof(T)) {
      ok = false;
      return T{};
    }
    uint64_t value = 0;
    for (size_t i = 0; i < sizeof(T); ++i) value |= static_cast<uint64_t>(data[pos + i]) << (8 * i);
    pos += sizeof(T);
    return static_cast<T>(value);
  }
  std::string_view bytes(uint64_t count) {
    if (!ok || size - pos < count) {
      ok = false;
      return {};
    }
    const std::string_view view(reinterpret_cast<const char*>(data + pos), count);
    pos += count;
    return view;
  }
  std::string string() { return std::string(bytes(get<uint32_t>())); }
  Cursor sub(uint64_t count) {
    const std::string_view view = bytes(count);
    return Cursor{reinterpret_cast<const uint8_t*>(view.data()), view.size(), 0, ok};
  }
  bool at_end() const { return pos == size; }
};

bool parse_schema(Cursor& in, Schema& schema) {
  schema.id = in.get<uint16_t>();
  schema.name = in.string();
  schema.encoding = in.string();
  schema.data = in.string();
  return in.ok;
}

bool parse_channel(Cursor& in, Channel& channel) {
  channel.id = in.get<uint16_t>();
  channel.schema_id = in.get<uint16_t>();
  channel.topic = in.string();
  channel.message_encoding = in.string();
  Cursor map = in.sub(in.get<uint32_t>());
  while (map.ok && !map.at_end()) {
    std::string key = map.string();
    channel.metadata.emplace_back(std::move(key), map.string());
  }
  return in.ok && map.ok;
}

bool same(const Schema& a, const Schema& b) { return a.name == b.name && a.encoding == b.encoding && a.data == b.data; }
bool same(const Channel& a, const Channel& b) {
  return a.schema_id == b.schema_id && a.topic == b.topic && a.message_encoding == b.message_encoding &&
         a.metadata == b.metadata;
}

struct ZstdDeleter {
  void operator()(ZSTD_CCtx* context) const { ZSTD_freeCCtx(context); }
  void operator()(ZSTD_DCtx* context) const { ZSTD_freeDCtx(context); }
};

// Decompresses a chunk's records. The output grows as data actually comes out, so a corrupt
// uncompressed_size cannot make us allocate a huge buffer; more or less output than it says
// is an error.
bool zstd_decompress(ZSTD_DCtx* context, const uint8_t* src, size_t src_bytes, uint64_t expected_bytes,
                     std::vector<uint8_t>& out, std::string& why) {
  ZSTD_DCtx_reset(context, ZSTD_reset_session_only);
  ZSTD_inBuffer in{src, src_bytes, 0};
  out.resize(std::min<uint64_t>(expected_bytes, std::max<size_t>(src_bytes * 4, 1 << 16)));
  size_t produced = 0;
  for (;;) {
    if (produced == out.size()) {
      if (out.size() > expected_bytes) {
        why = "zstd data is longer than its uncompressed_size";
        return false;
      }
      out.resize(std::min<uint64_t>(expected_bytes + 1, out.size() * 2 + 1));
    }
    ZSTD_outBuffer dst{out.data(), out.size(), produced};
    const size_t consumed_before = in.pos;
    const size_t hint = ZSTD_decompressStream(context, &dst, &in);
    if (ZSTD_isError(hint)) {
      why = std::string("zstd: ") + ZSTD_getErrorName(hint);
      return false;
    }
    const bool progressed = dst.pos != produced || in.pos != consumed_before;
    produced = dst.pos;
    if (hint == 0 && in.pos == in.size) break;  // every frame complete, all input used
    if (!progressed && dst.pos < dst.size) {
      why = "zstd data ends inside a frame";
      return false;
    }
  }
  if (produced != expected_bytes) {
    why = "zstd data is " + std::to_string(produced) + " bytes uncompressed, uncompressed_size says " +
          std::to_string(expected_bytes);
    return false;
  }
  out.resize(produced);
  return true;
}

}  // namespace

// ===================================== Writer =====================================

struct Writer::Impl {
  struct ChannelState {
    Channel channel;
    uint32_t sequence = 0;
    uint64_t message_count = 0;
    std::vector<std::pair<uint64_t, uint64_t>> chunk_index;  // (log time, offset in the open chunk's records)
  };
  struct ChunkIndex {
    uint64_t message_start_time_ns = 0, message_end_time_ns = 0;
    uint64_t chunk_start_offset = 0, chunk_length = 0;
    std::vector<std::pair<uint16_t, uint64_t>> message_index_offsets;  // channel -> file offset
    uint64_t message_index_length = 0;
    uint64_t compressed_size = 0, uncompressed_size = 0;
  };

  std::string path;
  WriterOptions options;
  std::FILE* file = nullptr;
  std::unique_ptr<ZSTD_CCtx, ZstdDeleter> zstd;
  uint64_t offset = 0;  // bytes written
  uint32_t crc = 0;     // running CRC-32: of the data section until Data End, then of the summary
  bool failed = false;
  std::string error;

  std::vector<Schema> schemas;         // id - 1
  std::vector<ChannelState> channels;  // id - 1
  std::vector<ChunkIndex> chunk_indexes;
  uint64_t message_count = 0, message_start_time_ns = 0, message_end_time_ns = 0;

  std::vector<uint8_t> chunk_records;  // the open chunk, uncompressed
  uint64_t chunk_message_count = 0, chunk_start_time_ns = 0, chunk_end_time_ns = 0;
  std::vector<uint8_t> scratch, compressed;

  ~Impl() {
    if (file != nullptr) std::fclose(file);
  }

  void fail(const std::string& what) {
    if (failed) return;
    failed = true;
    error = path + ": " + what;
  }

  // After a failure nothing more is written: the file stays a readable prefix.
  void write(const uint8_t* data, size_t size) {
    if (failed || size == 0) return;
    if (std::fwrite(data, 1, size, file) != size) return fail("write failed: " + errno_text());
    crc = crc32_update(crc, data, size);
    offset += size;
  }
  void write(const std::vector<uint8_t>& bytes) { write(bytes.data(), bytes.size()); }

  bool writable(const char* operation) {
    if (file == nullptr) fail(std::string(operation) + ": the writer is not open");
    return !failed;
  }

  void close_chunk() {
    if (chunk_message_count == 0 || failed) return;
    const uint32_t records_crc = crc32_update(0, chunk_records.data(), chunk_records.size());
    const uint8_t* payload = chunk_records.data();
    size_t payload_bytes = chunk_records.size();
    if (zstd) {
      compressed.resize(ZSTD_compressBound(chunk_records.size()));
      payload_bytes = ZSTD_compressCCtx(zstd.get(), compressed.data(), compressed.size(), chunk_records.data(),
                                        chunk_records.size(), options.zstd_level);
      if (ZSTD_isError(payload_bytes)) return fail(std::string("zstd: ") + ZSTD_getErrorName(payload_bytes));
      payload = compressed.data();
    }
    const std::string_view compression = zstd ? "zstd" : "";

    ChunkIndex index;
    index.message_start_time_ns = chunk_start_time_ns;
    index.message_end_time_ns = chunk_end_time_ns;
    index.chunk_start_offset = offset;
    index.compressed_size = payload_bytes;
    index.uncompressed_size = chunk_records.size();
    // The payload is written straight from its buffer, so the length is computed, not patched.
    const uint64_t content_bytes = 8 + 8 + 8 + 4 + (4 + compression.size()) + 8 + payload_bytes;
    index.chunk_length = kRecordHeaderBytes + content_bytes;
    scratch.clear();
    put<uint8_t>(scratch, static_cast<uint8_t>(Opcode::kChunk));
    put<uint64_t>(scratch, content_bytes);
    put<uint64_t>(scratch, chunk_start_time_ns);
    put<uint64_t>(scratch, chunk_end_time_ns);
    put<uint64_t>(scratch, chunk_records.size());
    put<uint32_t>(scratch, records_crc);
    put_string(scratch, compression);
    put<uint64_t>(scratch, payload_bytes);
    write(scratch);
    write(payload, payload_bytes);

    // One Message Index per channel with messages in the chunk, right after it.
    scratch.clear();
    for (ChannelState& state : channels) {
      if (state.chunk_index.empty()) continue;
      index.message_index_offsets.emplace_back(state.channel.id, offset + scratch.size());
      const size_t at = begin_record(scratch, Opcode::kMessageIndex);
      put<uint16_t>(scratch, state.channel.id);
      put<uint32_t>(scratch, static_cast<uint32_t>(state.chunk_index.size() * 16));
      for (const auto& [log_time_ns, record_offset] : state.chunk_index) {
        put<uint64_t>(scratch, log_time_ns);
        put<uint64_t>(scratch, record_offset);
      }
      end_record(scratch, at);
      state.chunk_index.clear();
    }
    index.message_index_length = scratch.size();
    write(scratch);

    chunk_indexes.push_back(std::move(index));
    chunk_records.clear();
    chunk_message_count = 0;
  }

  void put_statistics(std::vector<uint8_t>& out) const {
    const size_t at = begin_record(out, Opcode::kStatistics);
    put<uint64_t>(out, message_count);
    put<uint16_t>(out, static_cast<uint16_t>(schemas.size()));
    put<uint32_t>(out, static_cast<uint32_t>(channels.size()));
    put<uint32_t>(out, 0);  // attachments
    put<uint32_t>(out, 0);  // metadata
    put<uint32_t>(out, static_cast<uint32_t>(chunk_indexes.size()));
    put<uint64_t>(out, message_start_time_ns);
    put<uint64_t>(out, message_end_time_ns);
    // Every channel, those without messages too: an empty map would mean "not available".
    put<uint32_t>(out, static_cast<uint32_t>(channels.size() * (2 + 8)));
    for (const ChannelState& state : channels) {
      put<uint16_t>(out, state.channel.id);
      put<uint64_t>(out, state.message_count);
    }
    end_record(out, at);
  }

  static void put_chunk_index(std::vector<uint8_t>& out, const ChunkIndex& index, std::string_view compression) {
    const size_t at = begin_record(out, Opcode::kChunkIndex);
    put<uint64_t>(out, index.message_start_time_ns);
    put<uint64_t>(out, index.message_end_time_ns);
    put<uint64_t>(out, index.chunk_start_offset);
    put<uint64_t>(out, index.chunk_length);
    put<uint32_t>(out, static_cast<uint32_t>(index.message_index_offsets.size() * (2 + 8)));
    for (const auto& [channel_id, file_offset] : index.message_index_offsets) {
      put<uint16_t>(out, channel_id);
      put<uint64_t>(out, file_offset);
    }
    put<uint64_t>(out, index.message_index_length);
    put_string(out, compression);
    put<uint64_t>(out, index.compressed_size);
    put<uint64_t>(out, index.uncompressed_size);
    end_record(out, at);
  }

  void finish() {
    close_chunk();
    scratch.clear();
    size_t at = begin_record(scratch, Opcode::kDataEnd);
    put<uint32_t>(scratch, crc);  // data_section_crc: every byte before the Data End record
    end_record(scratch, at);
    write(scratch);

    crc = 0;  // the summary CRC starts with the summary
    const uint64_t summary_start = offset;
    struct Group {
      Opcode opcode;
      uint64_t start, length;
    };
    std::vector<Group> groups;
    // The summary is grouped by opcode; each group gets a Summary Offset record.
    auto write_group = [&](Opcode opcode, const auto& encode) {
      scratch.clear();
      encode(scratch);
      if (scratch.empty()) return;
      groups.push_back({opcode, offset, scratch.size()});
      write(scratch);
    };
    write_group(Opcode::kSchema, [&](std::vector<uint8_t>& out) {
      for (const Schema& schema : schemas) put_schema(out, schema);
    });
    write_group(Opcode::kChannel, [&](std::vector<uint8_t>& out) {
      for (const ChannelState& state : channels) put_channel(out, state.channel);
    });
    write_group(Opcode::kStatistics, [&](std::vector<uint8_t>& out) { put_statistics(out); });
    write_group(Opcode::kChunkIndex, [&](std::vector<uint8_t>& out) {
      for (const ChunkIndex& index : chunk_indexes) put_chunk_index(out, index, zstd ? "zstd" : "");
    });

    const uint64_t summary_offset_start = offset;
    scratch.clear();
    for (const Group& group : groups) {
      at = begin_record(scratch, Opcode::kSummaryOffset);
      put<uint8_t>(scratch, static_cast<uint8_t>(group.opcode));
      put<uint64_t>(scratch, group.start);
      put<uint64_t>(scratch, group.length);
      end_record(scratch, at);
    }
    write(scratch);

    // summary_crc covers the summary through the Footer's summary_offset_start field.
    scratch.clear();
    put<uint8_t>(scratch, static_cast<uint8_t>(Opcode::kFooter));
    put<uint64_t>(scratch, 8 + 8 + 4);
    put<uint64_t>(scratch, summary_start);
    put<uint64_t>(scratch, summary_offset_start);
    write(scratch);
    scratch.clear();
    put<uint32_t>(scratch, crc);
    scratch.insert(scratch.end(), std::begin(kMagic), std::end(kMagic));
    write(scratch);
  }
};

Writer::Writer() : impl_(std::make_unique<Impl>()) {}

Writer::~Writer() {
  std::string ignored;
  close(ignored);
}

bool Writer::open(const std::string& path, const WriterOptions& options, std::string& error) {
  try {
    if (impl_->file != nullptr) {
      error = path + ": the writer is already open on " + impl_->path;
      return false;
    }
    impl_ = std::make_unique<Impl>();
    Impl& w = *impl_;
    w.path = path;
    w.options = options;
    w.file = std::fopen(path.c_str(), "wb");
    if (w.file == nullptr) w.fail("cannot create: " + errno_text());
    if (!w.failed && options.zstd) {
      w.zstd.reset(ZSTD_createCCtx());
      if (!w.zstd) w.fail("cannot create a zstd context");
    }
    w.write(kMagic, sizeof kMagic);
    w.scratch.clear();
    const size_t at = begin_record(w.scratch, Opcode::kHeader);
    put_string(w.scratch, options.profile);
    put_string(w.scratch, options.library);
    end_record(w.scratch, at);
    w.write(w.scratch);
    if (!w.failed) return true;
    if (w.file != nullptr) std::fclose(w.file);
    w.file = nullptr;
    error = w.error;
    return false;
  } catch (const std::exception& e) {
    error = path + ": " + e.what();
    return false;
  }
}

uint16_t Writer::add_schema(std::string_view name, std::string_view encoding, std::string_view data) {
  Impl& w = *impl_;
  try {
    if (!w.writable("add_schema")) return 0;
    if (w.schemas.size() >= UINT16_MAX) {
      w.fail("add_schema: out of schema ids");
      return 0;
    }
    w.close_chunk();  // the Schema record goes into the data section between chunks
    Schema schema{static_cast<uint16_t>(w.schemas.size() + 1), std::string(name), std::string(encoding),
                  std::string(data)};
    w.scratch.clear();
    put_schema(w.scratch, schema);
    w.write(w.scratch);
    w.schemas.push_back(std::move(schema));
    return w.failed ? 0 : w.schemas.back().id;
  } catch (const std::exception& e) {
    w.fail(std::string("add_schema: ") + e.what());
    return 0;
  }
}

uint16_t Writer::add_channel(uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                             const std::vector<std::pair<std::string, std::string>>& metadata) {
  Impl& w = *impl_;
  try {
    if (!w.writable("add_channel")) return 0;
    if (schema_id > w.schemas.size()) {
      w.fail("add_channel: unknown schema " + std::to_string(schema_id));
      return 0;
    }
    if (w.channels.size() >= UINT16_MAX) {
      w.fail("add_channel: out of channel ids");
      return 0;
    }
    w.close_chunk();  // the Channel record goes before the chunk holding its first message
    Impl::ChannelState state;
    state.channel = {static_cast<uint16_t>(w.channels.size() + 1), schema_id, std::string(topic),
                     std::string(message_encoding), metadata};
    w.scratch.clear();
    put_channel(w.scratch, state.channel);
    w.write(w.scratch);
    w.channels.push_back(std::move(state));
    return w.failed ? 0 : w.channels.back().channel.id;
  } catch (const std::exception& e) {
    w.fail(std::string("add_channel: ") + e.what());
    return 0;
  }
}

void Writer::write_message(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns, const uint8_t* data,
                           size_t size) {
  Impl& w = *impl_;
  try {
    if (!w.writable("write_message")) return;
    if (channel_id == 0 || channel_id > w.channels.size()) {
      return w.fail("write_message: unknown channel " + std::to_string(channel_id));
    }
    Impl::ChannelState& state = w.channels[channel_id - 1];
    state.chunk_index.emplace_back(log_time_ns, w.chunk_records.size());
    const size_t at = begin_record(w.chunk_records, Opcode::kMessage);
    put<uint16_t>(w.chunk_records, channel_id);
    put<uint32_t>(w.chunk_records, ++state.sequence);
    put<uint64_t>(w.chunk_records, log_time_ns);
    put<uint64_t>(w.chunk_records, publish_time_ns);
    w.chunk_records.insert(w.chunk_records.end(), data, data + size);
    end_record(w.chunk_records, at);

    // Times are min/max, not first/last: log times need not be monotonic across channels.
    const bool first_in_chunk = w.chunk_message_count++ == 0;
    w.chunk_start_time_ns = first_in_chunk ? log_time_ns : std::min(w.chunk_start_time_ns, log_time_ns);
    w.chunk_end_time_ns = first_in_chunk ? log_time_ns : std::max(w.chunk_end_time_ns, log_time_ns);
    const bool first_in_file = w.message_count++ == 0;
    w.message_start_time_ns = first_in_file ? log_time_ns : std::min(w.message_start_time_ns, log_time_ns);
    w.message_end_time_ns = first_in_file ? log_time_ns : std::max(w.message_end_time_ns, log_time_ns);
    ++state.message_count;
    if (w.chunk_records.size() >= w.options.chunk_bytes) w.close_chunk();
  } catch (const std::exception& e) {
    w.fail(std::string("write_message: ") + e.what());
  }
}

void Writer::flush_chunk() {
  Impl& w = *impl_;
  try {
    if (!w.writable("flush_chunk")) return;
    w.close_chunk();
    if (!w.failed && std::fflush(w.file) != 0) w.fail("flush failed: " + errno_text());
  } catch (const std::exception& e) {
    w.fail(std::string("flush_chunk: ") + e.what());
  }
}

bool Writer::close(std::string& error) {
  Impl& w = *impl_;
  if (w.file != nullptr) {
    try {
      w.finish();
    } catch (const std::exception& e) {
      w.fail(std::string("close: ") + e.what());
    }
    if (std::fclose(w.file) != 0) w.fail("close failed: " + errno_text());
    w.file = nullptr;
  }
  error = w.error;
  return !w.failed;
}

uint64_t Writer::bytes_written() const { return impl_->offset; }
bool Writer::failed() const { return impl_->failed; }
const std::string& Writer::error() const { return impl_->error; }

// ===================================== Reader =====================================

namespace {

class LinearReader {
 public:
  LinearReader(const std::string& path, const MessageHandler& on_message, ReadSummary& out, std::string& error)
      : path_(path), on_message_(on_message), out_(out), error_(error) {}

  ~LinearReader() {
    if (file_ != nullptr) std::fclose(file_);
  }

  bool run() {
    file_ = std::fopen(path_.c_str(), "rb");
    struct stat info {};
    if (file_ == nullptr || ::fstat(::fileno(file_), &info) != 0) {
      error_ = path_ + ": " + errno_text();
      return false;
    }
    file_bytes_ = static_cast<uint64_t>(info.st_size);

    if (!read_magic("not an MCAP file (bad magic)")) return false;
    if (out_.truncated) return true;
    data_crc_ = crc32_update(0, kMagic, sizeof kMagic);
    offset_ = out_.last_good_offset = sizeof kMagic;

    for (;;) {
      uint8_t header[kRecordHeaderBytes];
      if (!read_whole(header, sizeof header)) return truncated();
      Cursor header_in{header, sizeof header};
      const auto opcode = static_cast<Opcode>(header_in.get<uint8_t>());
      const uint64_t content_bytes = header_in.get<uint64_t>();
      // A length past the end of the file: cut short, unless the file still ends with the
      // closing magic (then it was written whole and the length is corrupt).
      if (offset_ + sizeof header > file_bytes_ || content_bytes > file_bytes_ - offset_ - sizeof header) {
        if (ends_with_magic()) {
          record_offset_ = offset_;
          return fail("a record length of " + std::to_string(content_bytes) +
                      " bytes runs past the end of a file that ends with the closing magic (a corrupt length)");
        }
        return truncated();
      }
      content_.resize(content_bytes);
      if (!read_whole(content_.data(), content_.size())) return truncated();
      record_offset_ = offset_;
      chunk_record_offset_.reset();

      if (!seen_header_ && opcode != Opcode::kHeader) {
        return fail("expected a Header record, found opcode " + std::to_string(static_cast<int>(opcode)));
      }
      if (opcode == Opcode::kFooter) return footer(header);
      if (!seen_data_end_) {
        // The Data End's own CRC covers every byte before it.
        if (opcode == Opcode::kDataEnd && !data_end()) return false;
        data_crc_ = crc32_update(data_crc_, header, sizeof header);
        data_crc_ = crc32_update(data_crc_, content_.data(), content_.size());
        if (opcode != Opcode::kDataEnd && !record(opcode, Cursor{content_.data(), content_.size()})) return false;
      } else {
        // The summary repeats what the data section defined: only its CRC matters here.
        summary_crc_ = crc32_update(summary_crc_, header, sizeof header);
        summary_crc_ = crc32_update(summary_crc_, content_.data(), content_.size());
        if (opcode == Opcode::kSummaryOffset && first_summary_offset_ == 0) first_summary_offset_ = offset_;
      }
      offset_ += sizeof header + content_bytes;
      out_.last_good_offset = offset_;
    }
  }

 private:
  bool fail(const std::string& what) {
    const std::string inside =
        chunk_record_offset_ ? "in the Chunk's records at offset " + std::to_string(*chunk_record_offset_) + ": " : "";
    error_ = path_ + ": at byte " + std::to_string(record_offset_) + ": " + inside + what;
    return false;
  }
  bool truncated() {
    out_.truncated = true;
    return true;
  }
  bool ends_with_magic() {
    uint8_t tail[sizeof kMagic] = {};
    const long here = std::ftell(file_);
    const bool ok = file_bytes_ >= 2 * sizeof kMagic &&
                    std::fseek(file_, static_cast<long>(file_bytes_ - sizeof kMagic), SEEK_SET) == 0 &&
                    std::fread(tail, 1, sizeof tail, file_) == sizeof tail &&
                    std::memcmp(tail, kMagic, sizeof tail) == 0;
    (void)std::fseek(file_, here, SEEK_SET);
    return ok;
  }
  // A short read is the end of the file (it may still be being written).
  bool read_whole(void* data, size_t size) { return std::fread(data, 1, size, file_) == size; }

  // Both magics; a file ending inside one is truncated, not bad.
  bool read_magic(const char* complaint) {
    uint8_t magic[sizeof kMagic];
    const size_t got = std::fread(magic, 1, sizeof magic, file_);
    record_offset_ = offset_;
    if (std::memcmp(magic, kMagic, got) != 0) return fail(complaint);
    if (got < sizeof magic) truncated();
    return true;
  }

  bool record(Opcode opcode, Cursor in) {
    switch (opcode) {
      case Opcode::kHeader:
        if (seen_header_) return fail("a second Header record");
        seen_header_ = true;
        out_.profile = in.string();
        out_.library = in.string();
        return in.ok || fail("malformed Header record");
      case Opcode::kSchema: return schema(in);
      case Opcode::kChannel: return channel(in);
      case Opcode::kMessage: return message(in);
      case Opcode::kChunk: return chunk(in);
      default: return true;  // indexes, attachments, metadata, private and future records: skipped
    }
  }

  bool data_end() {
    Cursor in{content_.data(), content_.size()};
    const uint32_t stored_crc = in.get<uint32_t>();
    if (!in.ok) return fail("malformed Data End record");
    if (stored_crc != 0 && stored_crc != data_crc_) {
      return fail("data section CRC mismatch (stored " + std::to_string(stored_crc) + ", computed " +
                  std::to_string(data_crc_) + ")");
    }
    seen_data_end_ = true;
    out_.data_end = true;
    data_end_end_offset_ = offset_ + kRecordHeaderBytes + content_.size();
    return true;
  }

  bool footer(const uint8_t (&header)[kRecordHeaderBytes]) {
    Cursor in{content_.data(), content_.size()};
    const uint64_t summary_start = in.get<uint64_t>();
    const uint64_t summary_offset_start = in.get<uint64_t>();
    const uint32_t stored_crc = in.get<uint32_t>();
    if (!in.ok) return fail("malformed Footer record");
    if (seen_data_end_) {
      // The summary, if any, follows the Data End directly (indexed readers rely on it).
      if (summary_start != 0 && summary_start != data_end_end_offset_) {
        return fail("Footer summary_start " + std::to_string(summary_start) + " is not the end of the Data End (" +
                    std::to_string(data_end_end_offset_) + ")");
      }
      if (first_summary_offset_ != 0 && summary_offset_start != first_summary_offset_) {
        return fail("Footer summary_offset_start " + std::to_string(summary_offset_start) +
                    " is not the first Summary Offset record (" + std::to_string(first_summary_offset_) + ")");
      }
      summary_crc_ = crc32_update(summary_crc_, header, sizeof header);
      summary_crc_ = crc32_update(summary_crc_, content_.data(), kFooterPrefixBytes - kRecordHeaderBytes);
      if (stored_crc != 0 && stored_crc != summary_crc_) {
        return fail("summary CRC mismatch (stored " + std::to_string(stored_crc) + ", computed " +
                    std::to_string(summary_crc_) + ")");
      }
    }
    offset_ += kRecordHeaderBytes + content_.size();
    out_.last_good_offset = offset_;
    if (!read_magic("bad closing magic")) return false;
    if (out_.truncated) return true;
    offset_ += sizeof kMagic;
    record_offset_ = offset_;
    if (file_bytes_ > offset_) return fail(std::to_string(file_bytes_ - offset_) + " bytes after the closing magic");
    out_.complete = true;
    out_.last_good_offset = offset_;
    return true;
  }

  bool schema(Cursor& in) {
    Schema parsed;
    if (!parse_schema(in, parsed)) return fail("malformed Schema record");
    if (parsed.id == 0) return true;  // invalid by the spec; readers ignore it
    const auto [it, added] = schema_index_.try_emplace(parsed.id, out_.schemas.size());
    if (added) {
      out_.schemas.push_back(std::move(parsed));
    } else if (!same(out_.schemas[it->second], parsed)) {
      return fail("Schema " + std::to_string(parsed.id) + " redefined differently");
    }
    return true;
  }

  bool channel(Cursor& in) {
    Channel parsed;
    if (!parse_channel(in, parsed)) return fail("malformed Channel record");
    if (parsed.schema_id != 0 && !schema_index_.contains(parsed.schema_id)) {
      return fail("Channel " + std::to_string(parsed.id) + " refers to schema " + std::to_string(parsed.schema_id) +
                  ", which no Schema record defined before it");
    }
    const auto [it, added] = channel_index_.try_emplace(parsed.id, out_.channels.size());
    if (added) {
      out_.channels.push_back(std::move(parsed));
    } else if (!same(out_.channels[it->second], parsed)) {
      return fail("Channel " + std::to_string(parsed.id) + " redefined differently");
    }
    return true;
  }

  bool message(Cursor& in) {
    MessageView view{};
    view.channel_id = in.get<uint16_t>();
    view.sequence = in.get<uint32_t>();
    view.log_time_ns = in.get<uint64_t>();
    view.publish_time_ns = in.get<uint64_t>();
    if (!in.ok) return fail("malformed Message record");
    view.data = in.data + in.pos;
    view.size = in.size - in.pos;
    const auto it = channel_index_.find(view.channel_id);
    if (it == channel_index_.end()) {
      return fail("Message on channel " + std::to_string(view.channel_id) +
                  ", which no Channel record defined before it");
    }
    const bool first = out_.message_count++ == 0;
    out_.first_log_time_ns = first ? view.log_time_ns : std::min(out_.first_log_time_ns, view.log_time_ns);
    out_.last_log_time_ns = first ? view.log_time_ns : std::max(out_.last_log_time_ns, view.log_time_ns);
    std::string handler_error;
    if (on_message_ && !on_message_(out_.channels[it->second], view, handler_error)) {
      error_ = handler_error.empty()
                   ? path_ + ": at byte " + std::to_string(record_offset_) + ": stopped by the message handler"
                   : handler_error;
      return false;
    }
    return true;
  }

  bool chunk(Cursor& in) {
    const uint64_t start_time_ns = in.get<uint64_t>();
    const uint64_t end_time_ns = in.get<uint64_t>();
    const uint64_t uncompressed_bytes = in.get<uint64_t>();
    const uint32_t stored_crc = in.get<uint32_t>();
    const std::string compression = in.string();
    const std::string_view payload = in.bytes(in.get<uint64_t>());
    if (!in.ok) return fail("malformed Chunk record");
    const auto* payload_data = reinterpret_cast<const uint8_t*>(payload.data());

    Cursor records{payload_data, payload.size()};
    if (compression.empty()) {
      if (payload.size() != uncompressed_bytes) {
        return fail("uncompressed Chunk holds " + std::to_string(payload.size()) +
                    " bytes, its uncompressed_size says " + std::to_string(uncompressed_bytes));
      }
    } else if (compression == "zstd") {
      if (!zstd_) zstd_.reset(ZSTD_createDCtx());
      if (!zstd_) return fail("cannot create a zstd context");
      std::string why;
      if (!zstd_decompress(zstd_.get(), payload_data, payload.size(), uncompressed_bytes, chunk_records_, why)) {
        return fail("Chunk: " + why);
      }
      records = Cursor{chunk_records_.data(), chunk_records_.size()};
    } else {
      return fail("Chunk with unsupported compression '" + compression + "'");
    }
    const uint32_t computed_crc = crc32_update(0, records.data, records.size);
    if (stored_crc != 0 && stored_crc != computed_crc) {
      return fail("Chunk CRC mismatch (stored " + std::to_string(stored_crc) + ", computed " +
                  std::to_string(computed_crc) + ")");
    }

    // First the framing and time range of the whole chunk, so a bad chunk delivers nothing.
    entries_.clear();
    uint64_t message_count = 0, min_time_ns = 0, max_time_ns = 0;
    while (!records.at_end()) {
      const size_t at = records.pos;
      chunk_record_offset_ = at;
      const auto opcode = static_cast<Opcode>(records.get<uint8_t>());
      const uint64_t content_bytes = records.get<uint64_t>();
      Cursor content = records.sub(content_bytes);
      if (!records.ok) return fail("a record runs past the end of the chunk");
      if (opcode == Opcode::kMessage) {
        content.get<uint16_t>();
        content.get<uint32_t>();
        const uint64_t log_time_ns = content.get<uint64_t>();
        if (!content.ok) return fail("malformed Message record");
        min_time_ns = message_count == 0 ? log_time_ns : std::min(min_time_ns, log_time_ns);
        max_time_ns = message_count == 0 ? log_time_ns : std::max(max_time_ns, log_time_ns);
        ++message_count;
      }
      entries_.push_back({opcode, at + kRecordHeaderBytes, static_cast<size_t>(content_bytes)});
    }
    chunk_record_offset_.reset();
    if (message_count > 0 && (min_time_ns != start_time_ns || max_time_ns != end_time_ns)) {
      return fail("Chunk message times " + std::to_string(start_time_ns) + ".." + std::to_string(end_time_ns) +
                  " do not match its messages' " + std::to_string(min_time_ns) + ".." + std::to_string(max_time_ns));
    }

    for (const ChunkEntry& entry : entries_) {
      chunk_record_offset_ = entry.offset - kRecordHeaderBytes;
      Cursor content{records.data + entry.offset, entry.content_bytes};
      bool ok = true;
      switch (entry.opcode) {
        case Opcode::kSchema: ok = schema(content); break;
        case Opcode::kChannel: ok = channel(content); break;
        case Opcode::kMessage: ok = message(content); break;
        default: break;  // other records in chunks are skipped, as the spec asks
      }
      if (!ok) return false;
    }
    chunk_record_offset_.reset();
    return true;
  }

  const std::string& path_;
  const MessageHandler& on_message_;
  ReadSummary& out_;
  std::string& error_;

  std::FILE* file_ = nullptr;
  uint64_t file_bytes_ = 0;
  uint64_t offset_ = 0;                        // of the next top-level record
  uint64_t record_offset_ = 0;                 // of the record being handled (named in errors)
  std::optional<size_t> chunk_record_offset_;  // the record in the chunk being handled (named in errors)
  bool seen_header_ = false, seen_data_end_ = false;
  uint32_t data_crc_ = 0, summary_crc_ = 0;
  uint64_t data_end_end_offset_ = 0, first_summary_offset_ = 0;
  std::unordered_map<uint16_t, size_t> schema_index_, channel_index_;  // id -> index in out_
  std::vector<uint8_t> content_, chunk_records_;
  struct ChunkEntry {
    Opcode opcode;
    size_t offset, content_bytes;  // of the content, in the chunk's records
  };
  std::vector<ChunkEntry> entries_;
  std::unique_ptr<ZSTD_DCtx, ZstdDeleter> zstd_;
};

}  // namespace

bool read_file(const std::string& path, const MessageHandler& on_message, ReadSummary& out, std::string& error) {
  out = ReadSummary{};
  try {
    return LinearReader(path, on_message, out, error).run();
  } catch (const std::exception& e) {
    error = path + ": " + e.what();
    return false;
  }
}

}  // namespace ahead::mcap
