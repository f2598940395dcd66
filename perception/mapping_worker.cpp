#include "perception/mapping_worker.hpp"

#include <algorithm>
#include <exception>
#include <stdexcept>

namespace ahead::perception {

void MappingWorker::start(const MappingParams& params, rt::TimingMode mode) {
  stop();
  params_ = params;
  mapper_.configure(params);
  channel_.configure(mode, params.modelled_latency_ns);
  stop_.store(false);
  last_submit_ns_ = INT64_MIN / 2;
  version_ = 0;
  throw_from_job_.store(UINT64_MAX);
  jobs_taken_ = 0;
  fault_.clear();
  thread_ = std::thread([this] { run(); });
  running_ = true;
}

bool MappingWorker::stop(const std::string& save_path) {
  if (running_) {
    stop_.store(true, std::memory_order_release);
    channel_.wake();
    thread_.join();
    running_ = false;
  }
  return save_path.empty() || mapper_.save(save_path);
}

bool MappingWorker::maybe_submit(const DepthScan& scan, int64_t now_ns) noexcept {
  if (now_ns - last_submit_ns_ < params_.period_ns || channel_.busy()) return false;
  MappingRequest& request = channel_.request_buffer();
  request.stamp_ns = now_ns;
  request.pose = scan.pose();
  const auto& points = scan.map_points();
  request.count = static_cast<uint32_t>(std::min(points.size(), request.points.size()));
  std::copy_n(points.begin(), request.count, request.points.begin());
  if (!channel_.submit(now_ns)) return false;
  last_submit_ns_ = now_ns;
  return true;
}

void MappingWorker::run() {
  try {
    loop();
  } catch (const std::exception& e) {
    on_death(e.what());
  } catch (...) {
    on_death("unknown exception");
  }
}

void MappingWorker::on_death(const char* what) noexcept {
  try {
    fault_ = std::string("mapping worker died: ") + what;  // before the close: whoever sees it dead may read it
  } catch (...) {                                          // out of memory even here: the closed channel is what counts
  }
  channel_.close(nullptr);  // no grid for the scan in flight: the loop keeps the last one
}

void MappingWorker::loop() {
  while (const MappingRequest* request = channel_.wait_for_request(stop_)) {
    if (++jobs_taken_ >= throw_from_job_.load(std::memory_order_acquire)) {
      throw_from_job_.store(UINT64_MAX);
      throw std::runtime_error("injected fault (worker-throw)");
    }
    mapper_.integrate(request->pose, request->points.data(), request->count);
    StaticGrid& grid = channel_.result_buffer();
    mapper_.extract(request->pose.x_m, request->pose.y_m, grid);
    grid.stamp_ns = request->stamp_ns;
    grid.version = ++version_;
    channel_.publish();
  }
}

}  // namespace ahead::perception
