// MCAP files (https://mcap.dev/spec), the container Foxglove and ROS 2 tools read: a
// writer for the recording thread and a linear reader for replay.
//
// Layout the writer produces (every record: opcode u8 | content length u64 | content):
//   magic | Header | { Schema | Channel | Chunk + its Message Index records }... | Data End
//   | summary: Schema... Channel... Statistics ChunkIndex... | Summary Offset... | Footer | magic
// Schema and Channel records are written into the data section where they are added (the
// open chunk is closed first, so a linear reader sees them before their messages) and are
// repeated in the summary. Messages go into chunks (zstd or uncompressed) with per-channel
// message indexes, so indexed readers (@mcap/core's McapIndexedReader, `mcap` CLI) seek.
//
// The reader does not use the summary: it reads records from the start, so a file cut
// short by a crash reads up to its last whole record. Neither side throws.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ahead::mcap {

inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

struct WriterOptions {
  std::string profile;  // Header profile ("" or e.g. "ros2")
  std::string library = "ahead";
  size_t chunk_bytes = 1 << 20;  // a chunk closes once its uncompressed records reach this
  bool zstd = true;              // false: chunks uncompressed (compression "")
  int zstd_level = 1;
};

// Not real-time: allocates and does file I/O. Not thread-safe. The first failure (I/O,
// misuse such as an unknown channel id) is kept in error(); later writes are dropped so the
// file stays a valid prefix.
class Writer {
 public:
  Writer();
  ~Writer();  // closes if open (errors ignored)
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Creates path and writes the magic and Header. False when already open or on I/O error.
  bool open(const std::string& path, const WriterOptions& options, std::string& error);
  // Schema ids count from 1; 0 on failure (see error()).
  uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  // Channel ids count from 1; 0 on failure. schema_id 0: no schema.
  uint16_t add_channel(uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                       const std::vector<std::pair<std::string, std::string>>& metadata = {});
  // The sequence field counts per channel from 1.
  void write_message(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns, const uint8_t* data,
                     size_t size);
  // Closes the open chunk (Chunk + Message Index records) and flushes the file to the OS:
  // a crash afterwards keeps everything written so far.
  void flush_chunk();
  // Last chunk, Data End, summary, Summary Offsets, Footer, magic; closes the file.
  // Idempotent: later calls return the first call's result.
  bool close(std::string& error);

  uint64_t bytes_written() const;
  bool failed() const;
  const std::string& error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct Schema {
  uint16_t id = 0;
  std::string name, encoding;
  std::string data;
};

struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic, message_encoding;
  std::vector<std::pair<std::string, std::string>> metadata;
};

// data points into the reader's buffer: valid during the callback only.
struct MessageView {
  uint16_t channel_id;
  uint32_t sequence;
  uint64_t log_time_ns;
  uint64_t publish_time_ns;
  const uint8_t* data;
  size_t size;
};

struct ReadSummary {
  std::string profile, library;  // from the Header
  std::vector<Schema> schemas;   // in the order the data section defines them
  std::vector<Channel> channels;
  bool complete = false;          // Footer and closing magic seen
  bool truncated = false;         // the file ends inside a record, or before its Data End/Footer/magic
  bool data_end = false;          // Data End seen: every data record is here (a cut in the summary loses none)
  uint64_t last_good_offset = 0;  // end of the last whole top-level record (after the closing magic when complete)
  uint64_t message_count = 0;     // messages delivered
  uint64_t first_log_time_ns = 0, last_log_time_ns = 0;  // earliest and latest log time delivered (0: none)
};

using MessageHandler = std::function<bool(const Channel&, const MessageView&, std::string& error)>;

// Delivers every message in file order (chunks decompressed one by one; messages outside
// chunks too); unknown opcodes are skipped. Errors name the byte offset of the record at
// fault ("PATH: at byte N: ..."): bad magic, a chunk whose CRC or size does not match, an
// unknown compression, a malformed record, a data section or summary CRC mismatch. A
// chunk is checked whole before any of its messages is delivered. A file that ends inside
// a record is not an error: out.truncated is set, and the messages of the whole records
// before it were delivered. on_message returning false stops the read; its error is
// returned as is.
bool read_file(const std::string& path, const MessageHandler& on_message, ReadSummary& out, std::string& error);

}  // namespace ahead::mcap
