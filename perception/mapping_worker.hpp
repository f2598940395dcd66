// MappingWorker: the non-RT mapping thread. The loop hands it a scan's structure points
// about every 0.5 s (submit) and picks up the new static grid when it is ready (poll),
// both wait-free in real-time mode; in lockstep mode the grid becomes visible a modelled
// latency after the scan. The loop never touches the octree.
#pragma once

#include <array>
#include <atomic>
#include <string>
#include <thread>

#include "perception/depth_scan.hpp"
#include "perception/grid.hpp"
#include "perception/static_map.hpp"
#include "rt/worker_channel.hpp"

namespace ahead::perception {

struct MappingRequest {
  int64_t stamp_ns = 0;
  hal::Pose2D pose;
  uint32_t count = 0;
  std::array<MapPoint, kMaxMapPoints> points{};
};

class MappingWorker {
 public:
  ~MappingWorker() { stop(); }
  // Set-up (allocates): a fresh map and the thread.
  void start(const MappingParams& params, rt::TimingMode mode);
  // Joins the thread; writes the octree to save_path (.bt) first if given. False when
  // the file could not be written.
  bool stop(const std::string& save_path = "");

  // Loop side: hands over the scan's structure points if the worker is free and a
  // mapping period has passed; true when submitted.
  bool maybe_submit(const DepthScan& scan, int64_t now_ns) noexcept;
  // A new grid, if one is visible at now_ns.
  bool poll(int64_t now_ns, StaticGrid& out) noexcept { return channel_.poll(now_ns, out); }
  uint64_t jobs() const { return channel_.submitted(); }
  // Loop side, wait-free: false once the thread died (an exception caught at its barrier;
  // the channel is closed, the last grid stays). fault(): why (non-RT, once healthy() is false).
  bool healthy() const noexcept { return channel_.worker_alive(); }  // lockstep: deterministically
  const std::string& fault() const { return fault_; }
  // Fault injection: the first request submitted from now on throws in the thread (by its
  // number, so a recorded real-time run and its replay fail on the same one).
  void inject_throw() noexcept { throw_from_job_.store(channel_.submitted() + 1, std::memory_order_release); }
  void set_poll_trace(rt::PollTrace* trace, uint32_t channel) noexcept { channel_.set_poll_trace(trace, channel); }
  uint64_t refused() const { return channel_.refused(); }

 private:
  void run();
  void loop();
  void on_death(const char* what) noexcept;

  MappingParams params_;
  StaticMapper mapper_;
  rt::WorkerChannel<MappingRequest, StaticGrid> channel_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> throw_from_job_{UINT64_MAX};
  uint64_t jobs_taken_ = 0;  // the thread's
  std::string fault_;        // written by the dying thread, read after the join
  int64_t last_submit_ns_ = INT64_MIN / 2;
  uint64_t version_ = 0;
  bool running_ = false;
};

}  // namespace ahead::perception
