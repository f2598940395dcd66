#include "hal/candump_log.hpp"

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <ctime>

#include "hal/can_detail.hpp"
#include "rt/time.hpp"

namespace ahead::hal {

namespace {

constexpr char kHexUpper[] = "0123456789ABCDEF";

// Appends into a fixed buffer; remembers overflow instead of checking every call.
class LineWriter {
 public:
  LineWriter(char* out, size_t capacity) : out_(out), capacity_(capacity) {}
  void put(char c) {
    if (at_ + 1 < capacity_) out_[at_] = c;  // keep one byte for the NUL
    ++at_;
  }
  void put(const char* s) {
    while (*s != '\0') put(*s++);
  }
  void hex(uint32_t value, int digits) {
    for (int i = digits - 1; i >= 0; --i) put(kHexUpper[(value >> (4 * i)) & 0xF]);
  }
  void decimal(uint64_t value, int min_digits) {
    char digits[20];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + value % 10);
      value /= 10;
    } while (value != 0);
    for (int i = n; i < min_digits; ++i) put('0');
    while (n > 0) put(digits[--n]);
  }
  // Length written, or 0 when it did not fit.
  size_t finish() {
    if (capacity_ == 0) return 0;
    if (at_ + 1 > capacity_) {
      out_[0] = '\0';
      return 0;
    }
    out_[at_] = '\0';
    return at_;
  }

 private:
  char* out_;
  size_t capacity_;
  size_t at_ = 0;
};

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

bool parse_hex(std::string_view text, uint32_t& value) {
  if (text.empty() || text.size() > 8) return false;
  value = 0;
  for (char c : text) {
    const int v = hex_value(c);
    if (v < 0) return false;
    value = (value << 4) | static_cast<uint32_t>(v);
  }
  return true;
}

int64_t realtime_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * rt::kNsPerS + ts.tv_nsec;
}

}  // namespace

size_t format_candump_line(const CanFrame& frame, int64_t realtime_ns, const char* ifname, char* out,
                           size_t capacity) noexcept {
  if (out == nullptr || frame.dlc > 8) return 0;
  LineWriter w(out, capacity);
  const uint64_t ns = realtime_ns > 0 ? static_cast<uint64_t>(realtime_ns) : 0;
  w.put('(');
  w.decimal(ns / rt::kNsPerS, 10);  // "%010llu"
  w.put('.');
  w.decimal((ns % rt::kNsPerS) / rt::kNsPerUs, 6);  // "%06llu" microseconds
  w.put(") ");
  w.put(ifname != nullptr ? ifname : "");
  w.put(' ');
  // snprintf_canframe: an error frame keeps its flag in 8 digits; extended ids lose theirs.
  if (frame.error()) {
    w.hex(frame.id & (CanFrame::kExtendedMask | CanFrame::kErrorFlag), 8);
  } else if (frame.extended()) {
    w.hex(frame.id & CanFrame::kExtendedMask, 8);
  } else {
    w.hex(frame.id & CanFrame::kStandardMask, 3);
  }
  w.put('#');
  if (frame.remote() && !frame.error()) {
    w.put('R');
    if (frame.dlc != 0) w.put(kHexUpper[frame.dlc]);
  } else {
    for (size_t i = 0; i < frame.dlc; ++i) w.hex(frame.data[i], 2);
  }
  return w.finish();
}

bool parse_candump_line(std::string_view line, CanFrame& frame, int64_t& realtime_ns, std::string& ifname) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
  // candump -x appends the direction.
  if (line.size() > 2 && line[line.size() - 2] == ' ' &&
      (line.back() == 'T' || line.back() == 'R' || line.back() == 't' || line.back() == 'r')) {
    line.remove_suffix(2);
    while (!line.empty() && line.back() == ' ') line.remove_suffix(1);
  }
  // "(SECONDS.FRACTION) "
  if (line.empty() || line.front() != '(') return false;
  const size_t close = line.find(") ");
  const size_t dot = line.find('.');
  if (close == std::string_view::npos || dot == std::string_view::npos || dot > close) return false;
  const std::string_view seconds = line.substr(1, dot - 1);
  const std::string_view fraction = line.substr(dot + 1, close - dot - 1);
  if (seconds.empty() || seconds.size() > 11 || fraction.empty() || fraction.size() > 9) return false;
  int64_t s = 0;
  for (char c : seconds) {
    if (c < '0' || c > '9') return false;
    s = s * 10 + (c - '0');
  }
  int64_t f = 0;
  for (char c : fraction) {
    if (c < '0' || c > '9') return false;
    f = f * 10 + (c - '0');
  }
  for (size_t i = fraction.size(); i < 9; ++i) f *= 10;
  if (s >= INT64_MAX / rt::kNsPerS) return false;  // would not fit in int64 ns (year 2262)
  // "IFNAME FRAME", fields apart by one space or more: candump right-aligns the names
  // of interfaces logged together to the longest ("(...)  can0 ...", "(...) vcan10 ...").
  std::string_view rest = line.substr(close + 2);
  while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
  const size_t space = rest.find(' ');
  if (space == 0 || space == std::string_view::npos) return false;
  const std::string_view name = rest.substr(0, space);
  std::string_view text = rest.substr(space + 1);
  while (!text.empty() && text.front() == ' ') text.remove_prefix(1);
  const size_t hash = text.find('#');
  if (hash == std::string_view::npos) return false;

  CanFrame parsed;
  uint32_t id = 0;
  if (!parse_hex(text.substr(0, hash), id)) return false;
  if (hash == 3) {
    if (id > CanFrame::kStandardMask) return false;
    parsed.id = id;
  } else if (hash == 8) {
    if ((id & CanFrame::kErrorFlag) != 0) {
      if ((id & ~(CanFrame::kExtendedMask | CanFrame::kErrorFlag)) != 0) return false;
      parsed.id = id;  // an error frame: no EFF flag (lib.c parse_canframe)
    } else {
      if (id > CanFrame::kExtendedMask) return false;
      parsed.id = id | CanFrame::kExtendedFlag;
    }
  } else {
    return false;  // 5 digits: CAN XL
  }
  std::string_view payload = text.substr(hash + 1);
  if (!payload.empty() && payload.front() == '#') return false;  // CAN FD
  if (!payload.empty() && (payload.front() == 'R' || payload.front() == 'r')) {
    parsed.id |= CanFrame::kRemoteFlag;
    payload.remove_prefix(1);
    if (!payload.empty()) {
      const int dlc = hex_value(payload.front());
      if (dlc < 0 || dlc > 8) return false;
      parsed.dlc = static_cast<uint8_t>(dlc);
      payload.remove_prefix(1);
      if (dlc == 8 && payload.size() == 2 && payload.front() == '_') payload.remove_prefix(2);  // raw DLC 9..F
    }
    if (!payload.empty()) return false;
  } else {
    size_t n = 0;
    while (!payload.empty()) {
      if (payload.front() == '.') {  // lib.c accepts '.' between bytes
        payload.remove_prefix(1);
        continue;
      }
      if (n == 8 && payload.size() == 2 && payload.front() == '_') break;  // raw DLC 9..F: ignored
      if (payload.size() < 2 || n == 8) return false;
      const int hi = hex_value(payload[0]);
      const int lo = hex_value(payload[1]);
      if (hi < 0 || lo < 0) return false;
      parsed.data[n++] = static_cast<uint8_t>((hi << 4) | lo);
      payload.remove_prefix(2);
    }
    parsed.dlc = static_cast<uint8_t>(n);
  }
  frame = parsed;
  realtime_ns = s * rt::kNsPerS + f;
  ifname.assign(name);
  return true;
}

rt::Status CanLogRecorder::start(const std::string& path, const char* ifname_in_log, std::string* error) {
  if (writer_.joinable() || file_ != nullptr) {
    if (error != nullptr) *error = "CAN log: already recording";
    return {rt::StatusCode::kInvalidArgument, "CAN log already recording"};
  }
  const std::string ifname = ifname_in_log != nullptr ? ifname_in_log : "";
  if (ifname.empty() || ifname.find_first_of(" \t\n") != std::string::npos || ifname.size() > 15) {
    if (error != nullptr) *error = "CAN log: the interface name for the log must be 1..15 characters without spaces";
    return {rt::StatusCode::kInvalidArgument, "bad interface name for the CAN log"};
  }
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    if (error != nullptr) *error = "CAN log: cannot open '" + path + "': " + std::strerror(errno);
    return {rt::StatusCode::kIoError, "cannot open the CAN log"};
  }
  ifname_ = ifname;
  Entry stale;
  while (ring_.try_pop(stale)) {
  }  // left from an earlier recording's last moments
  {
    const std::lock_guard<std::mutex> lock(wake_mutex_);
    stop_requested_ = false;
  }
  writer_ = std::thread([this] {
    try {  // the thread's barrier: a failure ends the log, never the process
      writer_loop();
    } catch (...) {
      write_errors_.fetch_add(1, std::memory_order_relaxed);
    }
  });
  recording_.store(true, std::memory_order_release);
  return rt::Status::ok();
}

void CanLogRecorder::stop() noexcept {
  recording_.store(false, std::memory_order_release);
  if (writer_.joinable()) {
    {
      const std::lock_guard<std::mutex> lock(wake_mutex_);
      stop_requested_ = true;
    }
    wake_.notify_all();
    writer_.join();
  }
  if (file_ != nullptr) {
    drain();  // what the loop queued before recording_ went false
    if (std::fclose(file_) != 0) write_errors_.fetch_add(1, std::memory_order_relaxed);
    file_ = nullptr;
  }
}

void CanLogRecorder::writer_loop() {
  std::unique_lock<std::mutex> lock(wake_mutex_);
  while (!stop_requested_) {
    wake_.wait_for(lock, std::chrono::nanoseconds(kDrainPeriodNs), [this] { return stop_requested_; });
    lock.unlock();
    drain();
    lock.lock();
  }
}

void CanLogRecorder::drain() noexcept {
  char line[kCandumpLineMax + 1];
  Entry e;
  size_t written = 0;
  // At most one ring's worth per call, so that a producer that keeps up cannot hold us.
  for (size_t i = 0; i < kRingCapacity && ring_.try_pop(e); ++i) {
    const size_t n = format_candump_line(e.frame, e.realtime_ns, ifname_.c_str(), line, kCandumpLineMax);
    if (n == 0) {
      write_errors_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    line[n] = '\n';
    if (std::fwrite(line, 1, n + 1, file_) != n + 1) {
      write_errors_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    ++written;
  }
  if (written > 0) {
    if (std::fflush(file_) != 0) write_errors_.fetch_add(1, std::memory_order_relaxed);
    lines_written_.fetch_add(written, std::memory_order_relaxed);
  }
}

rt::Status CanLogRecorder::send(const CanFrame& frame, int64_t deadline_ns) noexcept {
  const rt::Status status = inner_.send(frame, deadline_ns);
  if (status.is_ok() && recording_.load(std::memory_order_acquire)) {
    (void)ring_.try_push(Entry{frame, realtime_now_ns()});  // full: counted by the ring (log_drops)
  }
  return status;
}

rt::Status CanLogRecorder::receive(CanRxFrame& out) noexcept {
  const rt::Status status = inner_.receive(out);
  if (status.is_ok() && recording_.load(std::memory_order_acquire)) {
    (void)ring_.try_push(Entry{out.frame, out.stamp_ns + detail::realtime_minus_monotonic_ns()});  // full: log_drops
  }
  return status;
}

}  // namespace ahead::hal
