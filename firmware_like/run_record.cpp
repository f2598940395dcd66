#include "firmware_like/run_record.hpp"

#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <chrono>
#include <cstring>
#include <exception>
#include <iterator>

namespace ahead::firmware {

const char* hal_call_name(HalCallKind kind) {
  switch (kind) {
    case HalCallKind::kEnable: return "enable";
    case HalCallKind::kDisable: return "disable";
    case HalCallKind::kClearFaults: return "clear_faults";
    case HalCallKind::kReadOdometry: return "read_odometry";
    case HalCallKind::kReadStatus: return "read_status";
    case HalCallKind::kReadPanorama: return "read_panorama";
    case HalCallKind::kSendVelocity: return "send_velocity";
  }
  return "?";
}

namespace {

constexpr char kMagic[8] = {'A', 'H', 'E', 'A', 'D', 'R', 'U', 'N'};
constexpr uint32_t kMaxPayloadBytes = 256u << 20;  // a frame of 12 x 1024 x 1024 depth fits compressed
constexpr int kZstdLevel = 1;                      // fast: the writer keeps up with 10 Hz panoramas

// Little-endian encoding of plain values.
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<uint8_t>& out) : out_(out) { out_.clear(); }
  template <typename T>
  void put(T value) {
    static_assert(std::is_trivially_copyable_v<T>);
    if constexpr (std::is_same_v<T, double>) {
      put(std::bit_cast<uint64_t>(value));
    } else if constexpr (std::is_same_v<T, float>) {
      put(std::bit_cast<uint32_t>(value));
    } else if constexpr (std::is_enum_v<T>) {
      put(static_cast<std::underlying_type_t<T>>(value));
    } else if constexpr (std::is_same_v<T, bool>) {
      put(static_cast<uint8_t>(value ? 1 : 0));
    } else {
      using U = std::make_unsigned_t<T>;
      const U u = static_cast<U>(value);
      for (size_t i = 0; i < sizeof(T); ++i) out_.push_back(static_cast<uint8_t>(u >> (8 * i)));
    }
  }
  void put_pose(const hal::Pose2D& p) {
    put(p.x_m);
    put(p.y_m);
    put(p.yaw_rad);
  }
  void put_text(std::string_view text) {
    put(static_cast<uint8_t>(text.size()));
    out_.insert(out_.end(), text.begin(), text.end());
  }

 private:
  std::vector<uint8_t>& out_;
};

class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  template <typename T>
  bool get(T& value) {
    if constexpr (std::is_same_v<T, double>) {
      uint64_t u = 0;
      if (!get(u)) return false;
      value = std::bit_cast<double>(u);
    } else if constexpr (std::is_same_v<T, float>) {
      uint32_t u = 0;
      if (!get(u)) return false;
      value = std::bit_cast<float>(u);
    } else if constexpr (std::is_enum_v<T>) {
      std::underlying_type_t<T> u{};
      if (!get(u)) return false;
      value = static_cast<T>(u);
    } else if constexpr (std::is_same_v<T, bool>) {
      uint8_t u = 0;
      if (!get(u) || u > 1) return false;
      value = u == 1;
    } else {
      if (size_ - at_ < sizeof(T)) return false;
      std::make_unsigned_t<T> u = 0;
      for (size_t i = 0; i < sizeof(T); ++i)
        u |= static_cast<decltype(u)>(static_cast<decltype(u)>(data_[at_ + i]) << (8 * i));
      at_ += sizeof(T);
      value = static_cast<T>(u);
    }
    return true;
  }
  bool get_pose(hal::Pose2D& p) { return get(p.x_m) && get(p.y_m) && get(p.yaw_rad); }
  template <size_t N>
  bool get_text(rt::FixedString<N>& out) {
    uint8_t n = 0;
    if (!get(n) || n > N || size_ - at_ < n) return false;
    out.assign(std::string_view(reinterpret_cast<const char*>(data_ + at_), n));
    at_ += n;
    return true;
  }
  size_t remaining() const { return size_ - at_; }
  const uint8_t* here() const { return data_ + at_; }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t at_ = 0;
};

void encode_command(ByteWriter& w, const hal::VelocityCommand& c) {
  w.put(c.stamp_ns);
  w.put(c.linear_mps);
  w.put(c.angular_radps);
  w.put(c.stop_episode);
}
bool decode_command(ByteReader& r, hal::VelocityCommand& c) {
  return r.get(c.stamp_ns) && r.get(c.linear_mps) && r.get(c.angular_radps) && r.get(c.stop_episode);
}

void encode_tick(const TickRecord& t, std::vector<uint8_t>& out) {
  ByteWriter w(out);
  w.put(t.tick);
  w.put(t.release_ns);
  w.put(t.overflowed);
  w.put(static_cast<uint8_t>(t.call_count));
  for (uint32_t i = 0; i < t.call_count; ++i) {
    const HalCall& c = t.calls[i];
    w.put(c.kind);
    w.put(c.status);
    w.put_text(c.status == rt::StatusCode::kOk ? std::string_view() : c.message.view());
    switch (c.kind) {
      case HalCallKind::kReadOdometry:
        w.put(c.odometry.stamp_ns);
        w.put_pose(c.odometry.pose);
        w.put(c.odometry.linear_mps);
        w.put(c.odometry.angular_radps);
        break;
      case HalCallKind::kReadStatus:
        w.put(c.base_status.stamp_ns);
        w.put(c.base_status.state);
        w.put(c.base_status.fault_bits);
        break;
      case HalCallKind::kReadPanorama: w.put(c.frame_sequence); break;
      case HalCallKind::kSendVelocity: encode_command(w, c.command); break;
      default: break;
    }
  }
  w.put(static_cast<uint8_t>(t.clock_read_count));
  for (uint32_t i = 0; i < t.clock_read_count; ++i) w.put(t.clock_reads[i]);
  w.put(static_cast<uint8_t>(t.poll_count));
  for (uint32_t i = 0; i < t.poll_count; ++i) w.put(t.polls[i]);
  const TickOutputs& o = t.outputs;
  w.put(o.paths_digest);
  w.put(o.tracks_digest);
  w.put(o.sogm_digest);
  w.put(o.risk_digest);
  w.put(o.plan_context);
  w.put(o.primitive_index);
  w.put(o.primitive_action);
  w.put(o.primitive_value);
  w.put(o.failsafe_state);
  encode_command(w, o.command);
}

bool decode_tick(ByteReader& r, TickRecord& t) {
  uint8_t calls = 0;
  if (!r.get(t.tick) || !r.get(t.release_ns) || !r.get(t.overflowed) || !r.get(calls) || calls > kMaxHalCallsPerTick)
    return false;
  t.call_count = calls;
  for (uint32_t i = 0; i < t.call_count; ++i) {
    HalCall& c = t.calls[i];
    if (!r.get(c.kind) || !r.get(c.status) || !r.get_text(c.message)) return false;
    if (c.kind < HalCallKind::kEnable || c.kind > HalCallKind::kSendVelocity || c.status > rt::StatusCode::kDataError)
      return false;
    bool ok = true;
    switch (c.kind) {
      case HalCallKind::kReadOdometry:
        ok = r.get(c.odometry.stamp_ns) && r.get_pose(c.odometry.pose) && r.get(c.odometry.linear_mps) &&
             r.get(c.odometry.angular_radps);
        break;
      case HalCallKind::kReadStatus:
        ok = r.get(c.base_status.stamp_ns) && r.get(c.base_status.state) && r.get(c.base_status.fault_bits) &&
             c.base_status.state <= hal::BaseState::kLost;
        break;
      case HalCallKind::kReadPanorama: ok = r.get(c.frame_sequence); break;
      case HalCallKind::kSendVelocity: ok = decode_command(r, c.command); break;
      default: break;
    }
    if (!ok) return false;
  }
  uint8_t reads = 0, polls = 0;
  if (!r.get(reads) || reads > kMaxClockReadsPerTick) return false;
  t.clock_read_count = reads;
  for (uint32_t i = 0; i < reads; ++i) {
    if (!r.get(t.clock_reads[i])) return false;
  }
  if (!r.get(polls) || polls > kMaxPollsPerTick) return false;
  t.poll_count = polls;
  for (uint32_t i = 0; i < polls; ++i) {
    if (!r.get(t.polls[i])) return false;
  }
  TickOutputs& o = t.outputs;
  return r.get(o.paths_digest) && r.get(o.tracks_digest) && r.get(o.sogm_digest) && r.get(o.risk_digest) &&
         r.get(o.plan_context) && r.get(o.primitive_index) && r.get(o.primitive_action) && r.get(o.primitive_value) &&
         r.get(o.failsafe_state) && decode_command(r, o.command) && r.remaining() == 0;
}

// Float depth compresses far better with its bytes split into planes (sign/exponent
// bytes together, mantissa bytes together).
void split_planes(const float* values, size_t count, std::vector<uint8_t>& out) {
  out.resize(count * 4);
  for (size_t i = 0; i < count; ++i) {
    const uint32_t u = std::bit_cast<uint32_t>(values[i]);
    for (size_t b = 0; b < 4; ++b) out[b * count + i] = static_cast<uint8_t>(u >> (8 * b));
  }
}

uint32_t crc_of(const uint8_t* data, size_t size) {
  return static_cast<uint32_t>(crc32(0L, data, static_cast<uInt>(size)));
}

// One record into the recording; false: malformed.
bool apply_record(RunRecordType type, const uint8_t* payload, size_t size, RunRecording& out) {
  ByteReader p(payload, size);
  const auto text = [&] { return std::string(reinterpret_cast<const char*>(payload), size); };
  switch (type) {
    case RunRecordType::kHeader: out.header_yaml = text(); return true;
    case RunRecordType::kEnd: out.end_yaml = text(); return true;
    case RunRecordType::kPlannerExchange: out.planner_lines.push_back(text()); return true;
    case RunRecordType::kGap: {
      uint64_t first_lost = 0;
      out.lost_from_tick.push_back(first_lost);
      return p.get(out.lost_from_tick.back());
    }
    case RunRecordType::kTick: {
      TickRecord tick;
      const bool ok = decode_tick(p, tick);
      out.ticks.push_back(tick);
      return ok;
    }
    case RunRecordType::kFrame: {
      RecordedFrame frame;
      const bool ok = p.get(frame.sequence) && p.get(frame.stamp_ns) && p.get_pose(frame.pose);
      frame.compressed.assign(p.here(), p.here() + p.remaining());
      out.frames.push_back(std::move(frame));
      return ok;
    }
  }
  return false;
}

constexpr char kMcapMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr std::string_view kReplayTopic = "/ahead/replay";
const std::string kReplayEncoding = "ahead-run-record-v" + std::to_string(kRunRecordVersion);
// The replay channel's schema: its binary layout, for a reader of the file.
constexpr std::string_view kReplaySchema =
    "AHead run record (docs/replay.md). Each message: u32 record type (1 header YAML, 2 frame, 3 tick, "
    "4 planner exchange JSON line, 5 gap, 6 end YAML), then the record's payload as in the native AHEADRUN "
    "format (little-endian); `ahead replay FILE.mcap` re-executes the run from these messages alone.";

bool load_mcap_recording(const std::string& path, bool allow_truncated, RunRecording& out, std::string& error) {
  uint64_t index = 0;
  mcap::ReadSummary summary;
  const auto on_message = [&](const mcap::Channel& channel, const mcap::MessageView& m, std::string& why) {
    if (channel.topic != kReplayTopic) return true;
    if (channel.message_encoding != kReplayEncoding) {
      why = path + ": its " + std::string(kReplayTopic) + " channel's encoding is '" + channel.message_encoding +
            "'; this build reads '" + kReplayEncoding + "'";
      return false;
    }
    ++index;
    ByteReader r(m.data, m.size);
    RunRecordType type{};
    if (!r.get(type) || !apply_record(type, r.here(), r.remaining(), out)) {
      why = path + ": message " + std::to_string(index) + " of " + std::string(kReplayTopic) + ": malformed record";
      return false;
    }
    return true;
  };
  if (!mcap::read_file(path, on_message, summary, error)) return false;
  // Cut in the summary: every record is there (the summary only repeats and indexes them).
  out.truncated = summary.truncated && !summary.data_end;
  out.last_good_offset = summary.last_good_offset;
  if (index == 0) {
    error = path + ": an MCAP file without the " + std::string(kReplayTopic) +
            " channel's records (not recorded by `--record-run`, or cut short before its first chunk)";
    return false;
  }
  if (out.header_yaml.empty()) {
    error = path + ": no header record";
    return false;
  }
  if (out.truncated && !allow_truncated) {
    error = path + ": the file is cut short: its last whole record ends at byte " +
            std::to_string(out.last_good_offset) + " (" + std::to_string(out.ticks.size()) +
            " whole ticks before it; replay them with --allow-truncated)";
    return false;
  }
  return true;
}

bool is_mcap_path(const std::string& path) {
  if (path.size() < 5) return false;
  std::string extension = path.substr(path.size() - 5);
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension == ".mcap";
}

}  // namespace

// ---- reading ----

bool load_run_recording(const std::string& path, bool allow_truncated, RunRecording& out, std::string& error) {
  out = RunRecording{};
  out.path = path;
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    error = "cannot open " + path;
    return false;
  }
  char magic[8] = {};
  file.read(magic, sizeof magic);
  if (file.gcount() == sizeof magic && std::memcmp(magic, kMcapMagic, sizeof magic) == 0) {
    file.close();
    return load_mcap_recording(path, allow_truncated, out, error);
  }
  file.seekg(0);
  const std::vector<uint8_t> bytes{std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
  const auto at = [&](uint64_t offset) { return path + ": at byte " + std::to_string(offset) + ": "; };
  if (bytes.size() < 12 || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    error = path + ": not a run recording (neither AHEADRUN nor MCAP magic)";
    return false;
  }
  ByteReader head(bytes.data() + 8, 4);
  uint32_t version = 0;
  (void)head.get(version);
  if (version != kRunRecordVersion) {
    error = path + ": recording version " + std::to_string(version) + ", this build reads version " +
            std::to_string(kRunRecordVersion);
    return false;
  }
  uint64_t offset = 12;
  out.last_good_offset = offset;
  while (offset < bytes.size()) {
    ByteReader r(bytes.data() + offset, bytes.size() - offset);
    RunRecordType type{};
    uint32_t size = 0;
    if (!r.get(type) || !r.get(size) || r.remaining() < static_cast<size_t>(size) + 4) {
      if (size > kMaxPayloadBytes) {
        error = at(offset) + "record of " + std::to_string(size) + " bytes (corrupt length)";
        return false;
      }
      out.truncated = true;
      break;
    }
    const uint8_t* payload = r.here();
    ByteReader crc_reader(payload + size, 4);
    uint32_t crc = 0;
    (void)crc_reader.get(crc);
    if (crc != crc_of(payload, size)) {
      error = at(offset) + "CRC mismatch (the file is corrupt)";
      return false;
    }
    if (!apply_record(type, payload, size, out)) {
      error = at(offset) + "malformed record of type " + std::to_string(static_cast<uint32_t>(type));
      return false;
    }
    offset += 8 + static_cast<uint64_t>(size) + 4;
    out.last_good_offset = offset;
  }
  if (out.header_yaml.empty()) {
    error = path + ": no header record";
    return false;
  }
  if (out.truncated && !allow_truncated) {
    error = path + ": the file is cut short after byte " + std::to_string(out.last_good_offset) + " (" +
            std::to_string(out.ticks.size()) + " whole ticks before it; replay them with --allow-truncated)";
    return false;
  }
  return true;
}

bool decode_frame(const RecordedFrame& recorded, hal::PanoramaFrame& frame, std::string& error) {
  const size_t per_view = static_cast<size_t>(frame.spec.width_px) * static_cast<size_t>(frame.spec.height_px);
  const size_t count = per_view * static_cast<size_t>(frame.spec.views);
  static thread_local std::vector<uint8_t> planes;
  planes.resize(count * 4);
  const size_t n =
      ZSTD_decompress(planes.data(), planes.size(), recorded.compressed.data(), recorded.compressed.size());
  if (ZSTD_isError(n) || n != planes.size()) {
    error = "frame " + std::to_string(recorded.sequence) + ": " +
            (ZSTD_isError(n) ? std::string(ZSTD_getErrorName(n)) : "size differs from the camera's");
    return false;
  }
  for (int v = 0; v < frame.spec.views; ++v) {
    float* depth = frame.depth_m[static_cast<size_t>(v)].ptr<float>();
    for (size_t i = 0; i < per_view; ++i) {
      const size_t k = static_cast<size_t>(v) * per_view + i;
      uint32_t u = 0;
      for (size_t b = 0; b < 4; ++b) u |= static_cast<uint32_t>(planes[b * count + k]) << (8 * b);
      depth[i] = std::bit_cast<float>(u);
    }
    frame.rgb[static_cast<size_t>(v)].setTo(0);
  }
  frame.sequence = recorded.sequence;
  frame.stamp_ns = recorded.stamp_ns;
  frame.pose = recorded.pose;
  return true;
}

// ---- writing ----

RunRecorder::RunRecorder() = default;
RunRecorder::~RunRecorder() {
  std::string ignored;
  (void)close("", ignored);
}

bool RunRecorder::open(const std::string& path, const std::string& header_yaml, const hal::CameraSpec& camera,
                       bool lockstep, const RecordViewParams& view, std::string& error) {
  camera_ = camera;
  lockstep_ = lockstep;
  view_params_ = view;
  if (is_mcap_path(path)) {
    mcap_ = std::make_unique<mcap::Writer>();
    mcap::WriterOptions options;
    options.chunk_bytes = static_cast<size_t>(view.chunk_kib) * 1024;
    if (!mcap_->open(path, options, error)) return false;
    replay_channel_ = mcap_->add_channel(mcap_->add_schema("ahead.RunRecord", kReplayEncoding, kReplaySchema),
                                         std::string(kReplayTopic), std::string(kReplayEncoding));
    view_encoder_.declare(*mcap_, camera);
    write_record(RunRecordType::kHeader, header_yaml);
    mcap_->flush_chunk();
    if (mcap_->failed()) {
      error = mcap_->error();
      return false;
    }
    open_view(camera);
  } else {
    file_.open(path, std::ios::binary | std::ios::trunc);
    if (!file_) {
      error = "cannot create " + path;
      return false;
    }
    file_.write(kMagic, sizeof kMagic);
    std::vector<uint8_t> version;
    ByteWriter(version).put(kRunRecordVersion);
    file_.write(reinterpret_cast<const char*>(version.data()), static_cast<std::streamsize>(version.size()));
    bytes_written_ = 12;
    write_record(RunRecordType::kHeader, header_yaml);
    file_.flush();
    if (!file_) {
      error = "cannot write " + path;
      return false;
    }
  }
  const size_t floats = static_cast<size_t>(camera.views * camera.width_px * camera.height_px);
  for (FrameSlot& s : slots_) s.depth.assign(floats, 0.0f);
  scratch_.reserve(floats * 4);
  compressed_.resize(ZSTD_compressBound(floats * 4));
  ring_ = std::make_unique<rt::SpscRing<QueuedTick, kRingTicks>>();
  current_ = QueuedTick{};
  stop_ = false;
  writer_dead_ = false;
  writer_ = std::thread([this] {
    try {  // the exception barrier: a failed writer ends the recording, never the run
      writer_loop();
    } catch (const std::exception& e) {
      fail(std::string("the writer thread failed: ") + e.what());
      writer_dead_.store(true, std::memory_order_release);
    } catch (...) {
      fail("the writer thread failed");
      writer_dead_.store(true, std::memory_order_release);
    }
  });
  return true;
}

void RunRecorder::open_view(const hal::CameraSpec& camera) {
  current_view_ = std::make_unique<ViewTick>();
  view_ring_ = std::make_unique<rt::SpscRing<ViewTick, kViewRingTicks>>();
  image_slots_.assign(kImageSlots, ImageSlot{});
  for (ImageSlot& s : image_slots_) {
    s.rgb.create(camera.height_px, camera.width_px, CV_8UC3);
    s.depth_m.create(camera.height_px, camera.width_px, CV_32FC1);
  }
  sogm_slots_.clear();
  for (size_t i = 0; i < kSogmSlots; ++i) sogm_slots_.push_back(std::make_unique<SogmSlot>());
  map_slots_.clear();
  for (size_t i = 0; i < kMapSlots; ++i) map_slots_.push_back(std::make_unique<MapSlot>());
}

uint8_t RunRecorder::acquire_view_slot(const std::atomic<uint64_t>& in_use, uint64_t reserved, size_t count) noexcept {
  const uint64_t all = count >= 64 ? ~0ull : (1ull << count) - 1;
  for (;;) {
    const uint64_t taken = (in_use.load(std::memory_order_acquire) | reserved) & all;
    if (taken != all) return static_cast<uint8_t>(std::countr_zero(~taken));
    // Real time never waits for the viewing channels; lockstep does, unless this tick
    // alone fills the pool (or the writer is gone).
    if (!lockstep_ || (reserved & all) == all || writer_dead_.load(std::memory_order_acquire)) {
      ++view_items_lost_;
      return kNoSlot;
    }
    std::this_thread::yield();
  }
}

void RunRecorder::note_forecast(const perception::Sogm& sogm) noexcept {
  if (!view_ring_ || view_params_.sogm_every_forecasts == 0 || sogm.stamp_ns == 0) return;  // 0: none yet
  if (forecasts_++ % view_params_.sogm_every_forecasts != 0 || current_view_->sogm_slot != kNoSlot) return;
  const uint8_t slot = acquire_view_slot(sogm_in_use_, 0, kSogmSlots);
  if (slot == kNoSlot) return;
  sogm_slots_[slot]->sogm = sogm;
  current_view_->sogm_slot = slot;
}

void RunRecorder::note_static_map(const perception::StaticGrid& map, int64_t now_ns) noexcept {
  if (!view_ring_ || map.version == 0 || map.version == last_map_version_ || current_view_->map_slot != kNoSlot) return;
  if (last_map_ns_ >= 0 && now_ns - last_map_ns_ < view_params_.map_period_ns) return;
  const uint8_t slot = acquire_view_slot(maps_in_use_, 0, kMapSlots);
  if (slot == kNoSlot) return;
  map_slots_[slot]->map = map;
  current_view_->map_slot = slot;
  last_map_version_ = map.version;
  last_map_ns_ = now_ns;
}

void RunRecorder::note_call(const HalCall& call) noexcept {
  TickRecord& r = current_.record;
  if (r.call_count == kMaxHalCallsPerTick) {
    r.overflowed = true;
    return;
  }
  r.calls[r.call_count++] = call;
}

void RunRecorder::note_clock_read(int64_t value_ns) noexcept {
  TickRecord& r = current_.record;
  if (r.clock_read_count == kMaxClockReadsPerTick) {
    r.overflowed = true;
    return;
  }
  r.clock_reads[r.clock_read_count++] = value_ns;
}

void RunRecorder::note_poll(uint32_t channel, rt::PollOutcome outcome) noexcept {
  TickRecord& r = current_.record;
  if (r.poll_count == kMaxPollsPerTick || channel >= kMaxTracedChannels) {
    r.overflowed = true;
    return;
  }
  r.polls[r.poll_count++] = static_cast<uint8_t>(channel | static_cast<uint32_t>(outcome) << 6);
}

void RunRecorder::note_frame(const hal::PanoramaFrame& frame) noexcept {
  if (!ring_) return;
  if (view_ring_ && frame.sequence != last_viewed_sequence_) {  // the camera views due for viewing
    last_viewed_sequence_ = frame.sequence;
    const uint64_t n = viewed_frames_++;
    for (int v = 0; v < camera_.views; ++v) {
      const uint32_t every = v == 0 ? view_params_.view0_every_frames : view_params_.views_every_frames;
      if (every == 0 || n % every != 0) continue;
      const uint8_t slot = acquire_view_slot(images_in_use_, current_view_->image_slots, kImageSlots);
      if (slot == kNoSlot) continue;
      ImageSlot& s = image_slots_[slot];
      s.view = static_cast<uint8_t>(v);
      s.frame_sequence = frame.sequence;
      s.stamp_ns = frame.stamp_ns;
      frame.rgb[static_cast<size_t>(v)].copyTo(s.rgb);  // same size and type: no allocation
      frame.depth_m[static_cast<size_t>(v)].copyTo(s.depth_m);
      current_view_->image_slots |= 1ull << slot;
    }
  }
  for (;;) {
    const uint32_t used = slots_in_use_.load(std::memory_order_acquire);
    const uint32_t reserved = used | current_.frame_slot_mask;
    if (current_.frame_slot_mask == ~0u) {  // this tick alone read more frames than there are slots
      current_.record.overflowed = true;
      return;
    }
    if (~reserved != 0) {
      const int slot = std::countr_zero(~reserved);
      FrameSlot& s = slots_[static_cast<size_t>(slot)];
      s.sequence = frame.sequence;
      s.stamp_ns = frame.stamp_ns;
      s.pose = frame.pose;
      const size_t per_view = static_cast<size_t>(camera_.width_px * camera_.height_px);
      for (int v = 0; v < camera_.views; ++v) {
        std::memcpy(s.depth.data() + static_cast<size_t>(v) * per_view,
                    frame.depth_m[static_cast<size_t>(v)].ptr<float>(), per_view * sizeof(float));
      }
      current_.frame_slot_mask |= 1u << slot;
      return;
    }
    if (!lockstep_ || writer_dead_.load(std::memory_order_acquire)) {  // this frame is lost (the tick goes too)
      ++frames_lost_;
      current_.frame_lost = true;
      return;
    }
    std::this_thread::yield();
  }
}

void RunRecorder::end_tick(uint64_t tick, int64_t release_ns, const TickOutputs& outputs) noexcept {
  if (!ring_) return;
  end_replay_tick(tick, release_ns, outputs);
  if (view_ring_) push_view();
}

void RunRecorder::end_replay_tick(uint64_t tick, int64_t release_ns, const TickOutputs& outputs) noexcept {
  current_.record.tick = tick;
  current_.record.release_ns = release_ns;
  current_.record.outputs = outputs;
  current_.gap_before = gap_pending_;
  current_.first_lost_tick = first_lost_tick_;
  const auto lose = [&] {
    ++ticks_lost_;
    if (!gap_pending_) first_lost_tick_ = tick;
    gap_pending_ = true;
    current_ = QueuedTick{};
  };
  if (current_.frame_lost) return lose();
  // The writer owns the slots from here; mark them before the ring publishes the tick.
  slots_in_use_.fetch_or(current_.frame_slot_mask, std::memory_order_acq_rel);
  while (!ring_->try_push(current_)) {
    if (!lockstep_ || writer_dead_.load(std::memory_order_acquire)) {
      slots_in_use_.fetch_and(~current_.frame_slot_mask, std::memory_order_acq_rel);
      return lose();
    }
    std::this_thread::yield();
  }
  gap_pending_ = false;
  current_ = QueuedTick{};
}

void RunRecorder::push_view() noexcept {
  ViewTick& v = *current_view_;
  const auto mark = [](std::atomic<uint64_t>& in_use, uint64_t bits, bool set) {
    if (set) {
      in_use.fetch_or(bits, std::memory_order_acq_rel);
    } else {
      in_use.fetch_and(~bits, std::memory_order_acq_rel);
    }
  };
  const auto bit = [](uint8_t slot) { return slot == kNoSlot ? 0ull : 1ull << slot; };
  const auto mark_all = [&](bool set) {
    mark(images_in_use_, v.image_slots, set);
    mark(sogm_in_use_, bit(v.sogm_slot), set);
    mark(maps_in_use_, bit(v.map_slot), set);
  };
  mark_all(true);  // the writer owns the slots from here
  while (!view_ring_->try_push(v)) {
    if (!lockstep_ || writer_dead_.load(std::memory_order_acquire)) {
      mark_all(false);
      ++view_ticks_lost_;
      view_items_lost_ +=
          static_cast<uint64_t>(std::popcount(v.image_slots)) + (v.sogm_slot != kNoSlot) + (v.map_slot != kNoSlot);
      break;
    }
    std::this_thread::yield();
  }
  v.image_slots = 0;
  v.sogm_slot = kNoSlot;
  v.map_slot = kNoSlot;
}

void RunRecorder::planner_exchange(std::string line) {
  std::lock_guard lock(planner_mutex_);
  planner_lines_.push_back(std::move(line));
}

void RunRecorder::fail(const std::string& why) {
  std::lock_guard lock(error_mutex_);
  if (error_.empty()) error_ = why;
}

void RunRecorder::write_record(RunRecordType type, const uint8_t* payload, size_t size) {
  if (mcap_) {
    std::vector<uint8_t> message;
    ByteWriter(message).put(static_cast<uint32_t>(type));
    message.insert(message.end(), payload, payload + size);
    const auto t = static_cast<uint64_t>(std::max<int64_t>(record_time_ns_, 0));
    mcap_->write_message(replay_channel_, t, t, message.data(), message.size());
    if (mcap_->failed()) fail("a write failed: " + mcap_->error());
    bytes_written_ = mcap_->bytes_written();
    return;
  }
  std::vector<uint8_t> head;
  ByteWriter w(head);
  w.put(static_cast<uint32_t>(type));
  w.put(static_cast<uint32_t>(size));
  w.put(crc_of(payload, size));  // (written after the payload)
  file_.write(reinterpret_cast<const char*>(head.data()), 8);
  file_.write(reinterpret_cast<const char*>(payload), static_cast<std::streamsize>(size));
  file_.write(reinterpret_cast<const char*>(head.data()) + 8, 4);
  bytes_written_ += 12 + size;
  if (!file_) fail("a write failed (disk full?)");
}

void RunRecorder::write_tick(const QueuedTick& queued) {
  std::vector<uint8_t> payload;
  if (queued.gap_before) {
    ByteWriter w(payload);
    w.put(queued.first_lost_tick);
    write_record(RunRecordType::kGap, payload);
  }
  // Frames in sequence order (the slots are not).
  std::vector<size_t> slots;
  for (size_t i = 0; i < kFrameSlots; ++i) {
    if ((queued.frame_slot_mask & (1u << i)) != 0) slots.push_back(i);
  }
  std::sort(slots.begin(), slots.end(), [&](size_t a, size_t b) { return slots_[a].sequence < slots_[b].sequence; });
  for (size_t i : slots) {
    const FrameSlot& s = slots_[i];
    record_time_ns_ = s.stamp_ns;
    ByteWriter w(payload);
    w.put(s.sequence);
    w.put(s.stamp_ns);
    w.put_pose(s.pose);
    split_planes(s.depth.data(), s.depth.size(), scratch_);
    // Everything is copied out of the slot: the loop may reuse it from here.
    slots_in_use_.fetch_and(~(1u << i), std::memory_order_acq_rel);
    const size_t n =
        ZSTD_compress(compressed_.data(), compressed_.size(), scratch_.data(), scratch_.size(), kZstdLevel);
    if (ZSTD_isError(n)) {
      fail(std::string("frame compression: ") + ZSTD_getErrorName(n));
      continue;
    }
    payload.insert(payload.end(), compressed_.begin(), compressed_.begin() + static_cast<std::ptrdiff_t>(n));
    write_record(RunRecordType::kFrame, payload);
  }
  record_time_ns_ = queued.record.release_ns;
  encode_tick(queued.record, payload);
  write_record(RunRecordType::kTick, payload);
}

void RunRecorder::write_view(const ViewTick& view) {
  std::array<const ImageSlot*, kImageSlots> images{};
  size_t count = 0;
  for (uint64_t bits = view.image_slots; bits != 0; bits &= bits - 1) {
    images[count++] = &image_slots_[static_cast<size_t>(std::countr_zero(bits))];
  }
  std::sort(images.begin(), images.begin() + static_cast<std::ptrdiff_t>(count),
            [](const ImageSlot* a, const ImageSlot* b) { return a->view < b->view; });
  // A failure here (an encoder, a PNG) stops the viewing channels, never the replay's.
  if (!viewing_failed_) {
    try {
      view_encoder_.encode(view, images.data(), count,
                           view.sogm_slot != kNoSlot ? sogm_slots_[view.sogm_slot].get() : nullptr,
                           view.map_slot != kNoSlot ? map_slots_[view.map_slot].get() : nullptr, *mcap_);
    } catch (const std::exception& e) {
      viewing_failed_ = true;
      fail(std::string("the viewing channels stopped (the replay channel goes on): ") + e.what());
    }
  }
  images_in_use_.fetch_and(~view.image_slots, std::memory_order_acq_rel);
  if (view.sogm_slot != kNoSlot) sogm_in_use_.fetch_and(~(1ull << view.sogm_slot), std::memory_order_acq_rel);
  if (view.map_slot != kNoSlot) maps_in_use_.fetch_and(~(1ull << view.map_slot), std::memory_order_acq_rel);
  if (mcap_->failed()) fail("a write failed: " + mcap_->error());
  bytes_written_ = mcap_->bytes_written();
}

void RunRecorder::writer_loop() {
  auto tick = std::make_unique<QueuedTick>();
  auto view = std::make_unique<ViewTick>();
  std::vector<std::string> lines;
  int64_t chunk_opened_ns = rt::monotonic_now_ns();
  const auto account_cpu = [this] {
    timespec cpu{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu);
    writer_cpu_ns_.store(static_cast<int64_t>(cpu.tv_sec) * 1'000'000'000 + cpu.tv_nsec);
  };
  for (;;) {
    const bool stopping = stop_.load(std::memory_order_acquire);
    bool wrote = false;
    // The exchanges queued before a tick was pushed go first: a file cut after that tick
    // still holds every answer it used.
    const auto write_lines = [&] {
      {
        std::lock_guard lock(planner_mutex_);
        lines.swap(planner_lines_);
      }
      for (const std::string& line : lines) write_record(RunRecordType::kPlannerExchange, line);
      wrote = wrote || !lines.empty();
      lines.clear();
    };
    // A crash loses at most the open chunk: it is closed at least every record.chunk_close_s.
    const auto close_chunk_when_due = [&](bool now_anyway) {
      const int64_t now = rt::monotonic_now_ns();
      if (mcap_ && (now - chunk_opened_ns >= view_params_.chunk_close_ns || now_anyway)) {
        mcap_->flush_chunk();
        chunk_opened_ns = now;
      }
    };
    while (ring_->try_pop(*tick)) {
      write_lines();
      write_tick(*tick);
      wrote = true;
      close_chunk_when_due(false);
    }
    write_lines();
    // The viewing channels after the replay records, one tick at a time while the replay
    // ring is empty: under load they fall behind first.
    while (view_ring_ && ring_->size() == 0 && view_ring_->try_pop(*view)) {
      write_view(*view);
      wrote = true;
      close_chunk_when_due(false);
    }
    if (mcap_) {
      close_chunk_when_due(stopping);
    } else if (wrote) {
      file_.flush();  // a crash loses at most what was still queued
    }
    if (stopping && ring_->size() == 0 && (!view_ring_ || view_ring_->size() == 0)) {
      account_cpu();
      return;
    }
    if (stopping) continue;
    std::unique_lock lock(wake_mutex_);
    wake_.wait_for(lock, std::chrono::milliseconds(5));
  }
}

bool RunRecorder::close(const std::string& end_yaml, std::string& error) {
  if (!writer_.joinable()) return true;
  stop_.store(true, std::memory_order_release);
  wake_.notify_one();
  writer_.join();
  // Ticks lost in real time at the end leave a gap there too.
  if (gap_pending_) {
    std::vector<uint8_t> payload;
    ByteWriter(payload).put(first_lost_tick_);
    write_record(RunRecordType::kGap, payload);
  }
  write_record(RunRecordType::kEnd, end_yaml);
  if (mcap_) {
    if (view_ring_ && !viewing_failed_) {
      try {
        view_encoder_.encode_metrics(end_yaml, *mcap_);
      } catch (const std::exception& e) {
        fail(std::string("/sim/metrics: ") + e.what());
      }
    }
    std::string why;
    if (!mcap_->close(why)) fail("closing the file failed: " + why);
    bytes_written_ = mcap_->bytes_written();
  } else {
    file_.close();
    if (!file_) fail("closing the file failed");
  }
  std::lock_guard lock(error_mutex_);
  error = error_;
  return error_.empty();
}

}  // namespace ahead::firmware
