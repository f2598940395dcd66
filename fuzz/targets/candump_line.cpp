// A line of a candump log (--can-log files). Accepted: a classic frame and an interface name.
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz/fuzz_check.hpp"
#include "hal/candump_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  ahead::hal::CanFrame frame;
  int64_t realtime_ns = 0;
  std::string ifname;
  if (!ahead::hal::parse_candump_line(line, frame, realtime_ns, ifname)) return 0;
  FUZZ_CHECK(frame.dlc <= 8, std::string(line));
  FUZZ_CHECK(!ifname.empty(), std::string(line));
  return 0;
}
