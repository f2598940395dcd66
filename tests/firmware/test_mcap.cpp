// MCAP files (firmware_like/mcap.hpp): what the writer writes reads back message for
// message, compressed or not, across chunks; the byte layout (header, chunks, message
// indexes, summary groups, summary offsets, footer, CRCs) is checked by a parser of the
// test's own; a file cut at any byte reads as truncated up to its last whole chunk; a
// corrupt file is an error naming the byte offset.
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "firmware_like/mcap.hpp"

namespace ahead::mcap {
namespace {

using Bytes = std::vector<uint8_t>;

std::string temp_path(const std::string& stem) {
  std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  for (char& c : test) c = c == '/' ? '_' : c;  // parameterised tests' names have slashes
  return (std::filesystem::temp_directory_path() /
          ("ahead_mcap_" + test + "_" + stem + "_" + std::to_string(::getpid()) + ".mcap"))
      .string();
}

Bytes read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const std::string& path, const Bytes& bytes, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(size));
}
void write_bytes(const std::string& path, const Bytes& bytes) { write_bytes(path, bytes, bytes.size()); }

uint32_t crc_of(const Bytes& b, uint64_t from, uint64_t to) {
  return static_cast<uint32_t>(crc32(0L, b.data() + from, static_cast<uInt>(to - from)));
}

// --- the test's own MCAP parser: independent of the library's ---

uint64_t le(const Bytes& b, uint64_t at, size_t bytes) {
  uint64_t value = 0;
  for (size_t i = 0; i < bytes; ++i) value |= static_cast<uint64_t>(b.at(at + i)) << (8 * i);
  return value;
}
void set_le(Bytes& b, uint64_t at, size_t bytes, uint64_t value) {
  for (size_t i = 0; i < bytes; ++i) b.at(at + i) = static_cast<uint8_t>(value >> (8 * i));
}

// Sequential little-endian fields of one record's content.
struct Fields {
  const Bytes& b;
  uint64_t at;
  uint64_t u(size_t bytes) {
    const uint64_t value = le(b, at, bytes);
    at += bytes;
    return value;
  }
  std::string string() {
    const uint64_t size = u(4);
    std::string text(b.begin() + static_cast<std::ptrdiff_t>(at), b.begin() + static_cast<std::ptrdiff_t>(at + size));
    at += size;
    return text;
  }
};

struct Record {
  uint8_t opcode = 0;
  uint64_t offset = 0;  // of the opcode
  uint64_t content_bytes = 0;
  uint64_t content() const { return offset + 9; }
  uint64_t end() const { return content() + content_bytes; }
};

// Records in [from, to); stops at the first that does not fit.
std::vector<Record> records_in(const Bytes& b, uint64_t from, uint64_t to) {
  std::vector<Record> out;
  for (uint64_t at = from; at + 9 <= to;) {
    const Record r{b[at], at, le(b, at + 1, 8)};
    if (r.end() > to) break;
    out.push_back(r);
    at = r.end();
  }
  return out;
}

struct Footer {
  uint64_t offset, summary_start, summary_offset_start;
  uint32_t summary_crc;
};
Footer footer_of(const Bytes& b) {
  const uint64_t at = b.size() - 8 - (9 + 20);
  EXPECT_EQ(b[at], 0x02);
  EXPECT_EQ(le(b, at + 1, 8), 20u);
  return {at, le(b, at + 9, 8), le(b, at + 17, 8), static_cast<uint32_t>(le(b, at + 25, 4))};
}

struct ChunkIndex {
  uint64_t start_ns, end_ns, chunk_offset, chunk_length;
  std::map<uint16_t, uint64_t> message_index_offsets;
  uint64_t message_index_length;
  std::string compression;
  uint64_t compressed_size, uncompressed_size;
};
ChunkIndex parse_chunk_index(const Bytes& b, const Record& r) {
  Fields f{b, r.content()};
  ChunkIndex c{};
  c.start_ns = f.u(8);
  c.end_ns = f.u(8);
  c.chunk_offset = f.u(8);
  c.chunk_length = f.u(8);
  const uint64_t map_end = f.u(4) + f.at;
  while (f.at < map_end) {
    const auto channel = static_cast<uint16_t>(f.u(2));
    c.message_index_offsets[channel] = f.u(8);
  }
  c.message_index_length = f.u(8);
  c.compression = f.string();
  c.compressed_size = f.u(8);
  c.uncompressed_size = f.u(8);
  EXPECT_EQ(f.at, r.end());
  return c;
}
std::vector<ChunkIndex> chunk_indexes_of(const Bytes& b) {
  const Footer footer = footer_of(b);
  std::vector<ChunkIndex> out;
  for (const Record& r : records_in(b, footer.summary_start, footer.summary_offset_start)) {
    if (r.opcode == 0x08) out.push_back(parse_chunk_index(b, r));
  }
  return out;
}
// Messages in a chunk, from its Message Index records.
uint64_t indexed_messages(const Bytes& b, const ChunkIndex& c) {
  uint64_t count = 0;
  for (const auto& [channel, at] : c.message_index_offsets) count += le(b, at + 9 + 2, 4) / 16;
  return count;
}

// --- what was written, to compare with what is read ---

struct Written {
  uint16_t channel_id;
  uint32_t sequence;
  uint64_t log_time_ns, publish_time_ns;
  Bytes data;
  bool operator==(const Written&) const = default;
};

std::vector<Written> read_all(const std::string& path, ReadSummary& summary, bool& ok, std::string& error) {
  std::vector<Written> out;
  ok = read_file(
      path,
      [&](const Channel& channel, const MessageView& m, std::string&) {
        EXPECT_EQ(channel.id, m.channel_id);
        out.push_back({m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns, Bytes(m.data, m.data + m.size)});
        return true;
      },
      summary, error);
  return out;
}

// Three channels (two schemas, one without), messages of varied sizes with log times that
// go back and forth between channels, a channel added midway; returns what it wrote.
std::vector<Written> write_sample(const std::string& path, const WriterOptions& options, int messages) {
  Writer w;
  std::string error;
  EXPECT_TRUE(w.open(path, options, error)) << error;
  const uint16_t pose_schema = w.add_schema("test.Pose", "jsonschema", R"({"type":"object"})");
  const uint16_t blob_schema = w.add_schema("test.Blob", "", "");
  const uint16_t pose = w.add_channel(pose_schema, "/pose", "json", {{"frame", "map"}, {"rate_hz", "10"}});
  const uint16_t blob = w.add_channel(blob_schema, "/blob", "ahead-run-record");
  uint16_t late = 0;
  std::vector<Written> written;
  std::map<uint16_t, uint32_t> sequence;
  for (int i = 0; i < messages; ++i) {
    if (i == messages / 2) late = w.add_channel(0, "/late", "text");
    const uint16_t channel = i % 3 == 0 ? pose : (i % 3 == 1 || late == 0 ? blob : late);
    const uint64_t log_time_ns = 1'000'000'000ull + static_cast<uint64_t>(i) * 1000 - (i % 2) * 1500;
    Written m{channel, ++sequence[channel], log_time_ns, static_cast<uint64_t>(i), {}};
    const std::string text = channel == pose ? R"({"x":)" + std::to_string(i) + "}" : std::string(i % 97, 'a' + i % 26);
    m.data.assign(text.begin(), text.end());
    w.write_message(m.channel_id, m.log_time_ns, m.publish_time_ns, m.data.data(), m.data.size());
    written.push_back(std::move(m));
  }
  EXPECT_TRUE(w.close(error)) << error;
  EXPECT_FALSE(w.failed());
  return written;
}

class RoundTrip : public ::testing::TestWithParam<bool> {};

TEST_P(RoundTrip, ManyMessagesOnSeveralChannelsAcrossChunksReadBackInOrder) {
  const std::string path = temp_path("sample");
  WriterOptions options;
  options.zstd = GetParam();
  options.chunk_bytes = 2048;
  options.profile = "ahead-test";
  const std::vector<Written> written = write_sample(path, options, 3000);

  ReadSummary summary;
  bool ok = false;
  std::string error;
  const std::vector<Written> read = read_all(path, summary, ok, error);
  ASSERT_TRUE(ok) << error;
  EXPECT_EQ(read, written);
  EXPECT_TRUE(summary.complete);
  EXPECT_FALSE(summary.truncated);
  EXPECT_EQ(summary.last_good_offset, std::filesystem::file_size(path));
  EXPECT_EQ(summary.message_count, written.size());
  EXPECT_EQ(summary.first_log_time_ns, 1'000'000'000ull - 500);         // i = 1
  EXPECT_EQ(summary.last_log_time_ns, 1'000'000'000ull + 2998 * 1000);  // i = 2998
  EXPECT_EQ(summary.profile, "ahead-test");
  EXPECT_EQ(summary.library, "ahead");
  ASSERT_EQ(summary.schemas.size(), 2u);
  EXPECT_EQ(summary.schemas[0].name, "test.Pose");
  EXPECT_EQ(summary.schemas[0].data, R"({"type":"object"})");
  EXPECT_EQ(summary.schemas[1].encoding, "");
  ASSERT_EQ(summary.channels.size(), 3u);
  EXPECT_EQ(summary.channels[0].topic, "/pose");
  EXPECT_EQ(summary.channels[0].schema_id, summary.schemas[0].id);
  EXPECT_EQ(summary.channels[0].metadata,
            (std::vector<std::pair<std::string, std::string>>{{"frame", "map"}, {"rate_hz", "10"}}));
  EXPECT_EQ(summary.channels[2].topic, "/late");
  EXPECT_EQ(summary.channels[2].schema_id, 0);

  const Bytes b = read_bytes(path);
  const std::vector<ChunkIndex> chunks = chunk_indexes_of(b);
  EXPECT_GT(chunks.size(), 20u);
  uint64_t indexed = 0;
  for (const ChunkIndex& c : chunks) {
    EXPECT_EQ(c.compression, GetParam() ? "zstd" : "");
    if (GetParam()) {
      EXPECT_LT(c.compressed_size, c.uncompressed_size);
    }
    indexed += indexed_messages(b, c);
  }
  EXPECT_EQ(indexed, written.size());
  std::filesystem::remove(path);
}

INSTANTIATE_TEST_SUITE_P(Compression, RoundTrip, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& zstd) { return zstd.param ? "zstd" : "none"; });

TEST(McapLayout, HeaderChunkIndexesSummaryGroupsAndFooterAreWhereTheSpecPutsThem) {
  const std::string path = temp_path("tiny");
  {
    Writer w;
    std::string error;
    WriterOptions options;
    options.zstd = false;
    options.profile = "p";
    ASSERT_TRUE(w.open(path, options, error)) << error;
    const uint16_t schema = w.add_schema("S", "jsonschema", "{}");
    const uint16_t a = w.add_channel(schema, "/a", "json");
    const uint16_t c = w.add_channel(schema, "/c", "json");
    const uint8_t data[] = {'{', '}'};
    w.write_message(a, 20, 19, data, 2);
    w.write_message(c, 10, 9, data, 2);
    w.write_message(a, 30, 29, data, 2);
    ASSERT_TRUE(w.close(error)) << error;
    EXPECT_TRUE(w.close(error)) << "close is idempotent";
    EXPECT_EQ(w.bytes_written(), std::filesystem::file_size(path));
  }
  const Bytes b = read_bytes(path);
  const Bytes magic = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  ASSERT_GT(b.size(), 16u);
  EXPECT_EQ(Bytes(b.begin(), b.begin() + 8), magic);
  EXPECT_EQ(Bytes(b.end() - 8, b.end()), magic);

  // Header: profile, library.
  const Record header{b[8], 8, le(b, 9, 8)};
  EXPECT_EQ(header.opcode, 0x01);
  Fields h{b, header.content()};
  EXPECT_EQ(h.string(), "p");
  EXPECT_EQ(h.string(), "ahead");
  EXPECT_EQ(h.at, header.end());

  // Footer -> summary; Data End right before it, its CRC over everything before it.
  const Footer footer = footer_of(b);
  const Record data_end{b[footer.summary_start - 13], footer.summary_start - 13, le(b, footer.summary_start - 12, 8)};
  EXPECT_EQ(data_end.opcode, 0x0F);
  EXPECT_EQ(data_end.content_bytes, 4u);
  EXPECT_EQ(le(b, data_end.content(), 4), crc_of(b, 0, data_end.offset));
  EXPECT_EQ(footer.summary_crc, crc_of(b, footer.summary_start, footer.offset + 9 + 16));

  // The data section: Schema, Channel, Channel, Chunk, Message Index x2, Data End.
  const std::vector<Record> data = records_in(b, 8, footer.summary_start);
  std::vector<uint8_t> opcodes;
  for (const Record& r : data) opcodes.push_back(r.opcode);
  EXPECT_EQ(opcodes, (std::vector<uint8_t>{0x01, 0x03, 0x04, 0x04, 0x06, 0x07, 0x07, 0x0F}));

  // Summary: records grouped by opcode, and a Summary Offset per group pointing at it.
  std::map<uint8_t, std::pair<uint64_t, uint64_t>> groups;  // opcode -> (start, length)
  uint8_t previous = 0;
  const std::vector<Record> summary = records_in(b, footer.summary_start, footer.summary_offset_start);
  ASSERT_FALSE(summary.empty());
  EXPECT_EQ(summary.back().end(), footer.summary_offset_start);
  for (const Record& r : summary) {
    if (r.opcode != previous) {
      EXPECT_FALSE(groups.contains(r.opcode)) << "opcode " << int(r.opcode) << " not grouped";
      groups[r.opcode] = {r.offset, 0};
    }
    groups[r.opcode].second += r.end() - r.offset;
    previous = r.opcode;
  }
  EXPECT_EQ(groups.size(), 4u);
  for (uint8_t opcode : {0x03, 0x04, 0x0B, 0x08}) EXPECT_TRUE(groups.contains(opcode)) << int(opcode);
  const std::vector<Record> offsets = records_in(b, footer.summary_offset_start, footer.offset);
  ASSERT_FALSE(offsets.empty());
  EXPECT_EQ(offsets.back().end(), footer.offset);
  std::map<uint8_t, std::pair<uint64_t, uint64_t>> pointed;
  for (const Record& r : offsets) {
    EXPECT_EQ(r.opcode, 0x0E);
    EXPECT_EQ(r.content_bytes, 17u);
    Fields f{b, r.content()};
    const auto opcode = static_cast<uint8_t>(f.u(1));
    const uint64_t start = f.u(8);
    pointed[opcode] = {start, f.u(8)};
  }
  EXPECT_EQ(pointed, groups);

  // Statistics.
  Fields s{b, groups[0x0B].first + 9};
  EXPECT_EQ(s.u(8), 3u);  // messages
  EXPECT_EQ(s.u(2), 1u);  // schemas
  EXPECT_EQ(s.u(4), 2u);  // channels
  EXPECT_EQ(s.u(4), 0u);  // attachments
  EXPECT_EQ(s.u(4), 0u);  // metadata
  EXPECT_EQ(s.u(4), 1u);  // chunks
  EXPECT_EQ(s.u(8), 10u);
  EXPECT_EQ(s.u(8), 30u);
  EXPECT_EQ(s.u(4), 20u);  // 2 x (u16 + u64)
  EXPECT_EQ(s.u(2), 1u);
  EXPECT_EQ(s.u(8), 2u);
  EXPECT_EQ(s.u(2), 2u);
  EXPECT_EQ(s.u(8), 1u);

  // The Chunk Index points at the chunk and its message indexes, whose offsets point at the
  // messages in the chunk's (uncompressed) records.
  const std::vector<ChunkIndex> chunks = chunk_indexes_of(b);
  ASSERT_EQ(chunks.size(), 1u);
  const ChunkIndex& ci = chunks[0];
  const Record& chunk = data[4];
  EXPECT_EQ(ci.chunk_offset, chunk.offset);
  EXPECT_EQ(ci.chunk_length, chunk.end() - chunk.offset);
  EXPECT_EQ(ci.start_ns, 10u);
  EXPECT_EQ(ci.end_ns, 30u);
  EXPECT_EQ(ci.compression, "");
  EXPECT_EQ(ci.message_index_length, data[6].end() - data[5].offset);
  Fields ch{b, chunk.content()};
  EXPECT_EQ(ch.u(8), 10u);
  EXPECT_EQ(ch.u(8), 30u);
  const uint64_t uncompressed = ch.u(8);
  const auto records_crc = static_cast<uint32_t>(ch.u(4));
  EXPECT_EQ(ch.string(), "");
  EXPECT_EQ(ch.u(8), uncompressed);
  const uint64_t records = ch.at;
  EXPECT_EQ(records + uncompressed, chunk.end());
  EXPECT_EQ(ci.uncompressed_size, uncompressed);
  EXPECT_EQ(ci.compressed_size, uncompressed);
  EXPECT_EQ(records_crc, crc_of(b, records, records + uncompressed));
  ASSERT_EQ(ci.message_index_offsets.size(), 2u);
  const std::map<uint16_t, std::vector<uint64_t>> expected_times = {{1, {20, 30}}, {2, {10}}};
  for (const auto& [channel, at] : ci.message_index_offsets) {
    EXPECT_EQ(b[at], 0x07);
    Fields mi{b, at + 9};
    EXPECT_EQ(mi.u(2), channel);
    const uint64_t entries = mi.u(4) / 16;
    std::vector<uint64_t> times;
    uint32_t sequence = 0;
    for (uint64_t i = 0; i < entries; ++i) {
      times.push_back(mi.u(8));
      const uint64_t message = records + mi.u(8);
      EXPECT_EQ(b[message], 0x05);
      EXPECT_EQ(le(b, message + 9, 2), channel);
      EXPECT_EQ(le(b, message + 11, 4), ++sequence);
      EXPECT_EQ(le(b, message + 15, 8), times.back());
      EXPECT_EQ(le(b, message + 23, 8), times.back() - 1);  // publish time
    }
    EXPECT_EQ(times, expected_times.at(channel));
  }
  std::filesystem::remove(path);
}

TEST(McapTruncation, AFileCutAtAnyByteReadsUpToItsLastWholeChunk) {
  const std::string path = temp_path("full");
  WriterOptions options;
  options.chunk_bytes = 512;
  const std::vector<Written> written = write_sample(path, options, 90);
  const Bytes b = read_bytes(path);
  const std::vector<ChunkIndex> chunks = chunk_indexes_of(b);
  ASSERT_GE(chunks.size(), 4u);
  std::vector<uint64_t> boundaries = {8};  // ends of the leading magic and each whole record
  for (const Record& r : records_in(b, 8, b.size() - 8)) boundaries.push_back(r.end());
  ASSERT_EQ(boundaries.back(), b.size() - 8) << "the records end at the closing magic";

  const std::string cut_path = temp_path("cut");
  for (uint64_t cut = 0; cut < b.size(); ++cut) {
    write_bytes(cut_path, b, cut);
    ReadSummary summary;
    bool ok = false;
    std::string error;
    const std::vector<Written> read = read_all(cut_path, summary, ok, error);
    ASSERT_TRUE(ok) << "cut at " << cut << ": " << error;
    EXPECT_TRUE(summary.truncated) << cut;
    EXPECT_FALSE(summary.complete) << cut;
    uint64_t last_good = 0;
    for (uint64_t boundary : boundaries) last_good = boundary <= cut ? boundary : last_good;
    EXPECT_EQ(summary.last_good_offset, last_good) << cut;
    uint64_t whole = 0;
    for (const ChunkIndex& c : chunks) whole += c.chunk_offset + c.chunk_length <= cut ? indexed_messages(b, c) : 0;
    ASSERT_EQ(read.size(), whole) << cut;
    EXPECT_TRUE(std::equal(read.begin(), read.end(), written.begin())) << cut;
  }
  std::filesystem::remove(path);
  std::filesystem::remove(cut_path);
}

TEST(McapTruncation, FlushedChunksSurviveAWriterThatNeverCloses) {
  const std::string path = temp_path("crash");
  Writer w;
  std::string error;
  ASSERT_TRUE(w.open(path, {}, error)) << error;
  const uint16_t channel = w.add_channel(0, "/t", "text");
  const uint8_t data[] = {'x'};
  for (uint64_t t = 1; t <= 5; ++t) w.write_message(channel, t, t, data, 1);
  w.flush_chunk();
  w.write_message(channel, 6, 6, data, 1);  // in the open chunk: lost in a crash

  ReadSummary summary;
  bool ok = false;
  const std::vector<Written> read = read_all(path, summary, ok, error);
  ASSERT_TRUE(ok) << error;
  EXPECT_EQ(read.size(), 5u);
  EXPECT_TRUE(summary.truncated);
  EXPECT_EQ(summary.last_good_offset, w.bytes_written());
  ASSERT_TRUE(w.close(error)) << error;
  ASSERT_TRUE(read_all(path, summary, ok, error).size() == 6 && ok) << error;
  std::filesystem::remove(path);
}

class McapCorruption : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = temp_path("bad");
    WriterOptions options;
    options.chunk_bytes = 1024;
    write_sample(path_, options, 120);
    bytes_ = read_bytes(path_);
    chunks_ = chunk_indexes_of(bytes_);
    ASSERT_GE(chunks_.size(), 3u);
  }
  void TearDown() override { std::filesystem::remove(path_); }

  // Reads bytes; the messages delivered, ok and error.
  size_t read(const Bytes& b, bool& ok, std::string& error) {
    write_bytes(path_, b);
    ReadSummary summary;
    return read_all(path_, summary, ok, error).size();
  }

  std::string path_;
  Bytes bytes_;
  std::vector<ChunkIndex> chunks_;
};

// A flip zstd does not notice (its frame header's unused bit, slack in an entropy table)
// decompresses to the same records: intact messages, so the chunk delivers them and the
// data section CRC at the Data End reports the change.
TEST_F(McapCorruption, AFlippedByteInACompressedChunkIsAnErrorNamingAnOffset) {
  const ChunkIndex& c = chunks_[1];
  const uint64_t payload = c.chunk_offset + 9 + 8 + 8 + 8 + 4 + (4 + 4) + 8;
  ASSERT_EQ(payload + c.compressed_size, c.chunk_offset + c.chunk_length);
  const uint64_t before = indexed_messages(bytes_, chunks_[0]);
  const std::string at_chunk = path_ + ": at byte " + std::to_string(c.chunk_offset) + ": ";
  const std::string at_data_end =
      path_ + ": at byte " + std::to_string(footer_of(bytes_).summary_start - 13) + ": data section CRC mismatch";
  uint64_t caught_at_chunk = 0;
  for (uint64_t at = payload; at < payload + c.compressed_size; ++at) {
    Bytes b = bytes_;
    b[at] ^= 0x10;
    bool ok = true;
    std::string error;
    const size_t delivered = read(b, ok, error);
    EXPECT_FALSE(ok) << at;
    if (error.starts_with(at_chunk)) {
      EXPECT_EQ(delivered, before) << at;
      ++caught_at_chunk;
    } else {
      EXPECT_TRUE(error.starts_with(at_data_end)) << at << ": " << error;
      EXPECT_EQ(delivered, 120u) << at;
    }
  }
  EXPECT_GT(caught_at_chunk, c.compressed_size * 9 / 10);
}

TEST_F(McapCorruption, ChunkHeaderFieldsThatDisagreeWithTheChunkAreErrors) {
  const ChunkIndex& c = chunks_[1];
  const std::string at_chunk = "at byte " + std::to_string(c.chunk_offset) + ": ";
  struct Case {
    uint64_t field;  // offset in the chunk's content
    size_t bytes;
    uint64_t value;
    const char* complaint;
  };
  for (const Case& k :
       {Case{0, 8, c.start_ns + 1, "times"}, Case{8, 8, c.end_ns - 1, "times"},
        Case{16, 8, c.uncompressed_size + 1, "uncompressed_size"}, Case{16, 8, uint64_t{1} << 60, "uncompressed_size"},
        Case{24, 4, 12345, "CRC mismatch"}, Case{32, 4, 0x21347a6c /* "lz4!" */, "unsupported compression 'lz4!'"}}) {
    Bytes b = bytes_;
    set_le(b, c.chunk_offset + 9 + k.field, k.bytes, k.value);
    bool ok = true;
    std::string error;
    read(b, ok, error);
    EXPECT_FALSE(ok) << k.complaint;
    EXPECT_NE(error.find(at_chunk), std::string::npos) << error;
    EXPECT_NE(error.find(k.complaint), std::string::npos) << error;
  }
}

TEST_F(McapCorruption, DataSectionAndSummaryCrcsAreChecked) {
  const Footer footer = footer_of(bytes_);
  Bytes b = bytes_;
  b[footer.summary_start - 13 - 1] ^= 1;  // the last Message Index: covered by the data section CRC only
  bool ok = true;
  std::string error;
  EXPECT_EQ(read(b, ok, error), 120u);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("at byte " + std::to_string(footer.summary_start - 13) + ": data section CRC mismatch"),
            std::string::npos)
      << error;

  b = bytes_;
  b[footer.summary_start + 20] ^= 1;
  read(b, ok, error);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("at byte " + std::to_string(footer.offset) + ": summary CRC mismatch"), std::string::npos)
      << error;
}

TEST_F(McapCorruption, BadMagicIsAnErrorAtByteZeroAndBadClosingMagicAtItsOffset) {
  Bytes b = bytes_;
  b[4] = 'X';
  bool ok = true;
  std::string error;
  EXPECT_EQ(read(b, ok, error), 0u);
  EXPECT_FALSE(ok);
  EXPECT_EQ(error, path_ + ": at byte 0: not an MCAP file (bad magic)");

  read(Bytes{'h', 'e', 'l', 'l', 'o'}, ok, error);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("at byte 0: not an MCAP file"), std::string::npos) << error;

  b = bytes_;
  b[b.size() - 3] = 'X';
  EXPECT_EQ(read(b, ok, error), 120u);
  EXPECT_FALSE(ok);
  EXPECT_EQ(error, path_ + ": at byte " + std::to_string(b.size() - 8) + ": bad closing magic");

  b = bytes_;
  b.push_back(0);
  read(b, ok, error);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("1 bytes after the closing magic"), std::string::npos) << error;
}

TEST_F(McapCorruption, AMalformedRecordInsideAChunkNamesTheChunkAndTheOffsetInIt) {
  // An uncompressed chunk whose first record claims more bytes than the chunk holds.
  const std::string path = temp_path("plain");
  WriterOptions options;
  options.zstd = false;
  write_sample(path, options, 10);
  Bytes b = read_bytes(path);
  std::filesystem::remove(path);
  const ChunkIndex c = chunk_indexes_of(b).at(0);
  const uint64_t records = c.chunk_offset + 9 + 8 + 8 + 8 + 4 + 4 + 8;
  set_le(b, records + 1, 8, c.uncompressed_size);
  set_le(b, c.chunk_offset + 9 + 24, 4, crc_of(b, records, records + c.uncompressed_size));
  bool ok = true;
  std::string error;
  EXPECT_EQ(read(b, ok, error), 0u);
  EXPECT_FALSE(ok);
  EXPECT_NE(error.find("at byte " + std::to_string(c.chunk_offset) +
                       ": in the Chunk's records at offset 0: a record runs past the end of the chunk"),
            std::string::npos)
      << error;
}

TEST_F(McapCorruption, UnknownOpcodesAreSkipped) {
  // Every Message Index becomes a private record (0x80); the data section CRC follows suit.
  Bytes b = bytes_;
  const Footer footer = footer_of(b);
  for (const Record& r : records_in(b, 8, footer.summary_start)) {
    if (r.opcode == 0x07) b[r.offset] = 0x80;
  }
  set_le(b, footer.summary_start - 4, 4, crc_of(b, 0, footer.summary_start - 13));
  bool ok = false;
  std::string error;
  EXPECT_EQ(read(b, ok, error), 120u);
  EXPECT_TRUE(ok) << error;
}

TEST_F(McapCorruption, AHandlerThatStopsTheReadHasItsErrorReturned) {
  ReadSummary summary;
  std::string error;
  int calls = 0;
  EXPECT_FALSE(read_file(
      path_,
      [&](const Channel&, const MessageView&, std::string& handler_error) {
        handler_error = "replay diverged";
        return ++calls < 7;
      },
      summary, error));
  EXPECT_EQ(calls, 7);
  EXPECT_EQ(error, "replay diverged");
}

TEST(McapWriter, MisuseIsAnErrorNotACorruptFile) {
  const std::string path = temp_path("misuse");
  Writer w;
  std::string error;
  EXPECT_EQ(w.add_channel(0, "/x", "json"), 0) << "not open";
  ASSERT_TRUE(w.open(path, {}, error)) << error;
  EXPECT_FALSE(w.open(path, {}, error));
  EXPECT_FALSE(w.failed()) << "a refused open leaves the open writer as it was";
  EXPECT_EQ(w.add_channel(3, "/x", "json"), 0) << "unknown schema";
  EXPECT_TRUE(w.failed());
  EXPECT_NE(w.error().find("unknown schema 3"), std::string::npos) << w.error();
  EXPECT_FALSE(w.close(error));
  EXPECT_EQ(error, w.error());

  ASSERT_TRUE(w.open(path, {}, error)) << error;
  const uint8_t data[] = {1};
  w.write_message(9, 1, 1, data, 1);
  EXPECT_FALSE(w.close(error));
  EXPECT_NE(error.find("write_message: unknown channel 9"), std::string::npos) << error;
  EXPECT_FALSE(w.open("/nonexistent-dir/x.mcap", {}, error));
  EXPECT_NE(error.find("/nonexistent-dir/x.mcap: cannot create"), std::string::npos) << error;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ahead::mcap
