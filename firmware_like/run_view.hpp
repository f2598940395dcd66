// The viewing channels of an MCAP run recording (`--record-run FILE.mcap`,
// docs/visualize.md): what the loop hands the recorder's writer thread each tick, and its
// encoding as JSON messages in Foxglove's schemas (and ours, declared as JSON Schemas).
//
// The loop side fills a ViewTick in place (fixed size, trivially copyable: it crosses an
// rt::SpscRing) and copies the large items (camera views, the SOGM, the static map) into
// preallocated slots; everything that allocates (JSON, base64, PNG) runs on the writer.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "firmware_like/failsafe.hpp"
#include "firmware_like/mcap.hpp"
#include "hal/camera.hpp"
#include "hal/types.hpp"
#include "perception/grid.hpp"
#include "perception/sogm.hpp"
#include "perception/types.hpp"
#include "planning/action_script.hpp"
#include "planning/decision.hpp"
#include "planning/risk_schema.hpp"
#include "rt/executive.hpp"

namespace ahead::firmware {

// How much of a run the viewing channels show (the parameter table's record.*).
struct RecordViewParams {
  uint32_t view0_every_frames = 1;         // camera view 0's images every this many panoramas (0: none)
  uint32_t views_every_frames = 10;        // the other views' (0: none)
  uint32_t sogm_every_forecasts = 5;       // the SOGM grids every this many forecasts (0: none)
  int64_t map_period_ns = 1'000'000'000;   // the static map when it changed, at most this often
  uint32_t chunk_kib = 1024;               // MCAP chunk size: a crash loses at most the open chunk
  int64_t chunk_close_ns = 1'000'000'000;  // ... which is also closed after this long (wall time)
};

// A simulated person as the simulator has it (truth, not what perception sees).
struct TruthPerson {
  hal::Point2 position_m;
  hal::Point2 velocity_mps;
  float radius_m = 0.0f;
  float height_m = 0.0f;
  uint16_t id = 0;
};
inline constexpr size_t kMaxTruthPeople = 64;

inline constexpr uint8_t kNoSlot = 0xff;

// One tick as the viewing channels show it.
struct ViewTick {
  uint64_t tick = 0;
  int64_t release_ns = 0;
  hal::OdometrySample odometry;
  hal::VelocityCommand command;  // what the supervisor sent
  uint8_t failsafe_state = 0;    // FailsafeState
  uint64_t failsafe_transitions = 0;
  FailsafeTransition last_transition;
  uint32_t stage_count = 0;
  std::array<const char*, rt::Executive::kMaxStages> stage_names{};  // static storage
  std::array<int64_t, rt::Executive::kMaxStages> stage_time_ns{};    // -1: not run this tick
  uint32_t simulator_stages = 0;  // bit per stage: the simulated HAL's work (not the controller's)
  bool has_perception = false;
  perception::TrackSet tracks;
  perception::PathSet paths;
  bool has_risk = false;
  planning::RiskSet risk;
  bool has_plan = false;  // a hierarchical agent's plan
  uint64_t plan_context = 0;
  planning::DecisionReason plan_reason = planning::DecisionReason::kStart;
  planning::BrainDecision brain;       // the newest Brain answer the loop used
  rt::FixedString<63> plan_direction;  // D_k of the chosen path
  planning::Script script;             // the script being executed
  bool has_truth = false;              // the simulated HAL's people
  uint32_t truth_count = 0;            // (at most kMaxTruthPeople kept)
  std::array<TruthPerson, kMaxTruthPeople> truth{};
  uint64_t image_slots = 0;  // the recorder's image slots holding this tick's camera views (a bit each)
  uint8_t sogm_slot = kNoSlot;
  uint8_t map_slot = kNoSlot;
};

// Preallocated copies of the large items.
struct ImageSlot {
  uint8_t view = 0;
  uint64_t frame_sequence = 0;
  int64_t stamp_ns = 0;
  cv::Mat rgb;      // CV_8UC3 (BGR)
  cv::Mat depth_m;  // CV_32FC1
};
struct SogmSlot {
  perception::Sogm sogm;
};
struct MapSlot {
  perception::StaticGrid map;
};

// An 8-bit BGR image (CV_8UC3) as a PNG file's bytes (RGB, filter 0, zlib level 1); raw
// is scratch. Throws std::runtime_error when zlib fails.
void encode_png(const cv::Mat& bgr, std::vector<uint8_t>& raw, std::vector<uint8_t>& png);

// The writer thread's side: declares the channels, turns ViewTicks into messages.
class RunViewEncoder {
 public:
  void declare(mcap::Writer& writer, const hal::CameraSpec& camera);
  // The tick's messages (the items in its slots too; the slots are the caller's to free).
  void encode(const ViewTick& tick, const ImageSlot* const* images, size_t image_count, const SogmSlot* sogm,
              const MapSlot* map, mcap::Writer& writer);
  // /sim/metrics: the end record's YAML as JSON, stamped at the last tick.
  void encode_metrics(const std::string& end_yaml, mcap::Writer& writer);

 private:
  void write_json(uint16_t channel, int64_t stamp_ns, const std::string& json, mcap::Writer& writer);

  hal::CameraSpec camera_;
  uint16_t tf_ = 0, odom_ = 0, people_ = 0, paths_ = 0, truth_ = 0, map_ = 0, risk_ = 0, decision_ = 0, command_ = 0,
           failsafe_ = 0, stages_ = 0, metrics_ = 0;
  std::vector<uint16_t> rgb_, depth_;  // per view
  std::vector<uint16_t> sogm_;         // static, movable 0..T-1, dynamic 0..T-1
  // What was published last (the channels that change less often than every tick).
  int64_t last_tracks_stamp_ns_ = -1, last_paths_stamp_ns_ = -1, last_risk_stamp_ns_ = -1;
  uint64_t last_plan_context_ = 0, last_transitions_ = ~0ull;
  int64_t last_release_ns_ = 0;
  std::vector<uint8_t> bytes_;  // scratch
};

}  // namespace ahead::firmware
