// Run recordings (`--record-run FILE`, `ahead replay FILE`): every HAL call the loop
// made (odometry, base status, panoramas, velocity commands) with what it returned, the
// planner's exchanges with an LLM, and each tick's outputs (digests of the candidate
// paths, tracks, SOGM and risk set; the executed primitive; the command sent), so the
// controller can be re-run without the simulator or the LLM and checked tick by tick.
//
// File format (little-endian): the magic "AHEADRUN", a u32 version, then records
//   u32 type | u32 payload bytes | payload | u32 CRC-32 of the payload (zlib's)
// in the order they happened: a header (YAML: agent, seed, parameters, mission, faults),
// per tick its frames (depth only; perception reads no colour), then the tick (its HAL
// calls and outputs), planner exchanges (one JSON line each, the replay backend's
// format) as they complete, a gap record where a real-time run lost records, and an end
// record (YAML: ticks, metrics). A file cut short (a crash) reads up to its last whole
// record. docs/replay.md describes every field.
//
// A path ending in ".mcap" gives an MCAP file instead (docs/visualize.md): the same
// records, each a message on the channel /ahead/replay (u32 type | payload; the chunks'
// CRCs replace the records'), and the viewing channels in Foxglove's schemas
// (firmware_like/run_view.hpp). A file cut short reads up to its last whole chunk.
//
// The loop side is allocation-free and wait-free after open(): it fills a tick record
// in place and hands it to a writer thread through an rt::SpscRing, frames through a
// pool of preallocated slots. Lockstep waits for the writer when the ring is full (the
// results do not depend on it); real time drops the tick and marks a gap instead. The
// viewing channels have a ring and slots of their own, which the writer serves after the
// replay records: under load they fall behind first, and real time drops and counts
// them, never waiting.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "firmware_like/mcap.hpp"
#include "firmware_like/run_view.hpp"
#include "hal/base.hpp"
#include "hal/camera.hpp"
#include "rt/fixed_string.hpp"
#include "rt/spsc_ring.hpp"
#include "rt/status.hpp"
#include "rt/worker_channel.hpp"

namespace ahead::firmware {

inline constexpr uint32_t kRunRecordVersion = 1;

enum class RunRecordType : uint32_t { kHeader = 1, kFrame = 2, kTick = 3, kPlannerExchange = 4, kGap = 5, kEnd = 6 };

enum class HalCallKind : uint8_t {
  kEnable = 1,
  kDisable,
  kClearFaults,
  kReadOdometry,
  kReadStatus,
  kReadPanorama,
  kSendVelocity,
};
const char* hal_call_name(HalCallKind kind);

// One call across the HAL as the controller made it, and what it got back.
struct HalCall {
  HalCallKind kind = HalCallKind::kEnable;
  rt::StatusCode status = rt::StatusCode::kOk;
  rt::FixedString<47> message;   // the status message when not ok
  hal::OdometrySample odometry;  // read_odometry's result
  hal::BaseStatus base_status;   // read_status's result
  hal::VelocityCommand command;  // send_velocity's argument
  uint64_t frame_sequence = 0;   // read_panorama: the frame (its pixels in a frame record)
};

// What a tick produced, compared bit for bit on replay.
struct TickOutputs {
  uint64_t paths_digest = 0;   // perception::PathSet (0: perception not running)
  uint64_t tracks_digest = 0;  // perception::TrackSet
  uint64_t sogm_digest = 0;    // perception::Sogm
  uint64_t risk_digest = 0;    // planning::RiskSet (0: no PRA)
  uint64_t plan_context = 0;   // the hierarchical controller's plan: its context (0: none)
  uint32_t primitive_index = 0;
  uint8_t primitive_action = 0xff;  // planning::Action of the primitive being executed; 0xff: none
  float primitive_value = 0.0f;
  uint8_t failsafe_state = 0;
  hal::VelocityCommand command;  // what the supervisor sent the base
};

inline constexpr size_t kMaxHalCallsPerTick = 8;
inline constexpr size_t kMaxClockReadsPerTick = 64;
inline constexpr size_t kMaxPollsPerTick = 64;
// A traced worker decision's byte: channel | outcome (rt::PollOutcome) << 6.
inline constexpr uint32_t kMaxTracedChannels = 64;

// The HAL calls since the previous tick's record (the first tick's include the enable()
// of the start) and the tick's outputs. A real-time run also records its timing: every
// value the loop's clock gave, and each worker poll with a request in flight (whether it
// found the result), so a replay takes the same timing decisions (rt::PollTrace).
struct TickRecord {
  uint64_t tick = 0;
  int64_t release_ns = 0;
  uint32_t call_count = 0;
  bool overflowed = false;  // past a capacity below: the recording is unusable from here
  std::array<HalCall, kMaxHalCallsPerTick> calls{};
  uint32_t clock_read_count = 0;
  std::array<int64_t, kMaxClockReadsPerTick> clock_reads{};
  uint32_t poll_count = 0;
  std::array<uint8_t, kMaxPollsPerTick> polls{};
  TickOutputs outputs;
};

// One panorama's depth as the controller read it.
struct RecordedFrame {
  uint64_t sequence = 0;
  int64_t stamp_ns = 0;
  hal::Pose2D pose;
  std::vector<uint8_t> compressed;  // zstd of the depth, views x rows x cols float32, byte planes split
};

// A recording read back (load_run_recording).
struct RunRecording {
  std::string path;
  std::string header_yaml;
  std::string end_yaml;  // empty: the run did not finish writing (cut short)
  std::vector<TickRecord> ticks;
  std::vector<RecordedFrame> frames;       // in sequence order
  std::vector<std::string> planner_lines;  // the replay backend's JSONL, one exchange each
  std::vector<uint64_t> lost_from_tick;    // real time lost the records of these ticks on (up to the next)
  bool truncated = false;                  // the file ends inside a record
  uint64_t last_good_offset = 0;           // the end of the last whole record
};

// Reads a recording. A bad magic, version or CRC, or a malformed record, is an error
// naming the offset; a file that ends inside a record is an error naming the last good
// offset unless allow_truncated (then it holds what came before, truncated = true).
[[nodiscard]] bool load_run_recording(const std::string& path, bool allow_truncated, RunRecording& out,
                                      std::string& error);
// A frame's depth, decompressed into frame (allocated for the recording's camera).
[[nodiscard]] bool decode_frame(const RecordedFrame& recorded, hal::PanoramaFrame& frame, std::string& error);

class RunRecorder {
 public:
  RunRecorder();
  ~RunRecorder();
  RunRecorder(const RunRecorder&) = delete;
  RunRecorder& operator=(const RunRecorder&) = delete;

  // Set-up: creates the file, writes the header, allocates the frame slots and starts
  // the writer thread. lockstep: the loop waits for a full ring (else drops and marks).
  // view: what an MCAP file's viewing channels show (unused for the native format).
  [[nodiscard]] bool open(const std::string& path, const std::string& header_yaml, const hal::CameraSpec& camera,
                          bool lockstep, const RecordViewParams& view, std::string& error);
  bool is_open() const { return writer_.joinable(); }
  bool viewing() const { return view_ring_ != nullptr; }  // an MCAP file with its viewing channels

  // Loop side (allocation-free): calls and frames go into the current tick's record.
  void note_call(const HalCall& call) noexcept;
  void note_frame(const hal::PanoramaFrame& frame) noexcept;
  void note_clock_read(int64_t value_ns) noexcept;  // real time: the loop's clock
  void note_poll(uint32_t channel, rt::PollOutcome outcome) noexcept;
  // Viewing (MCAP) only: the tick's view, filled in place before end_tick; the SOGM of
  // every forecast and the static map when it changes (each copied when due).
  ViewTick& view_tick() noexcept { return *current_view_; }
  void note_forecast(const perception::Sogm& sogm) noexcept;
  void note_static_map(const perception::StaticGrid& map, int64_t now_ns) noexcept;
  // Completes the current tick and hands it (and its view) to the writer.
  void end_tick(uint64_t tick, int64_t release_ns, const TickOutputs& outputs) noexcept;

  // Any non-RT thread (the planner workers): one exchange, a JSON line.
  void planner_exchange(std::string line);

  // Writes what is queued and the end record, closes the file. Idempotent; false (with a
  // reason) when a write failed at any time.
  bool close(const std::string& end_yaml, std::string& error);

  uint64_t ticks_lost() const { return ticks_lost_; }    // real time: the ring was full
  uint64_t frames_lost() const { return frames_lost_; }  // ... or no frame slot was free
  uint64_t bytes_written() const { return bytes_written_.load(); }
  // Viewing: ticks and items (camera views, grids) real time dropped (ring or slots full).
  uint64_t view_ticks_lost() const { return view_ticks_lost_; }
  uint64_t view_items_lost() const { return view_items_lost_; }
  int64_t writer_cpu_ns() const { return writer_cpu_ns_.load(); }  // the writer thread's CPU time (after close)

 private:
  static constexpr size_t kRingTicks = 256;
  static constexpr size_t kFrameSlots = 32;
  struct FrameSlot {
    uint64_t sequence = 0;
    int64_t stamp_ns = 0;
    hal::Pose2D pose;
    std::vector<float> depth;  // views x rows x cols
  };
  struct QueuedTick {
    TickRecord record;
    uint32_t frame_slot_mask = 0;  // frames of this tick (slots), written before it
    bool frame_lost = false;       // no slot was free: the tick is lost too
    bool gap_before = false;       // ticks were lost just before this one ...
    uint64_t first_lost_tick = 0;  // ... from this one on
  };
  static constexpr size_t kViewRingTicks = 64;
  static constexpr size_t kImageSlots = 64;
  static constexpr size_t kSogmSlots = 3;
  static constexpr size_t kMapSlots = 2;
  void writer_loop();
  void write_tick(const QueuedTick& queued);
  void write_view(const ViewTick& view);
  void end_replay_tick(uint64_t tick, int64_t release_ns, const TickOutputs& outputs) noexcept;
  void push_view() noexcept;
  uint8_t acquire_view_slot(const std::atomic<uint64_t>& in_use, uint64_t reserved, size_t count) noexcept;
  void write_record(RunRecordType type, const uint8_t* payload, size_t size);
  void write_record(RunRecordType type, const std::vector<uint8_t>& payload) {
    write_record(type, payload.data(), payload.size());
  }
  void write_record(RunRecordType type, const std::string& payload) {
    write_record(type, reinterpret_cast<const uint8_t*>(payload.data()), payload.size());
  }
  void fail(const std::string& why);
  void open_view(const hal::CameraSpec& camera);

  hal::CameraSpec camera_;
  bool lockstep_ = true;
  std::ofstream file_;                  // the native format
  std::unique_ptr<mcap::Writer> mcap_;  // or MCAP
  uint16_t replay_channel_ = 0;
  int64_t record_time_ns_ = 0;  // writer: the run's time of the record being written (MCAP log time)
  std::thread writer_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> writer_dead_{false};  // the writer threw: the loop stops waiting for it
  std::mutex wake_mutex_;                 // the writer sleeps on it between polls; the loop never takes it
  std::condition_variable wake_;

  // Loop side.
  QueuedTick current_;
  uint64_t ticks_lost_ = 0, frames_lost_ = 0;
  bool gap_pending_ = false;
  uint64_t first_lost_tick_ = 0;
  std::unique_ptr<rt::SpscRing<QueuedTick, kRingTicks>> ring_;
  std::array<FrameSlot, kFrameSlots> slots_;
  std::atomic<uint32_t> slots_in_use_{0};  // bit per slot: filled by the loop, freed by the writer

  // Viewing (MCAP): the same scheme, a bit per slot.
  RecordViewParams view_params_;
  std::unique_ptr<ViewTick> current_view_;
  std::unique_ptr<rt::SpscRing<ViewTick, kViewRingTicks>> view_ring_;
  std::vector<ImageSlot> image_slots_;
  std::vector<std::unique_ptr<SogmSlot>> sogm_slots_;
  std::vector<std::unique_ptr<MapSlot>> map_slots_;
  std::atomic<uint64_t> images_in_use_{0}, sogm_in_use_{0}, maps_in_use_{0};
  uint64_t viewed_frames_ = 0, last_viewed_sequence_ = ~0ull, forecasts_ = 0;
  uint64_t last_map_version_ = 0;
  int64_t last_map_ns_ = -1;
  uint64_t view_ticks_lost_ = 0, view_items_lost_ = 0;
  RunViewEncoder view_encoder_;  // writer thread
  bool viewing_failed_ = false;  // writer thread: the encoder threw, later views are dropped
  std::atomic<int64_t> writer_cpu_ns_{0};

  // Other threads.
  std::mutex planner_mutex_;
  std::vector<std::string> planner_lines_;  // queued for the writer
  std::mutex error_mutex_;
  std::string error_;
  std::atomic<uint64_t> bytes_written_{0};
  std::vector<uint8_t> scratch_, compressed_;  // writer thread
};

}  // namespace ahead::firmware
