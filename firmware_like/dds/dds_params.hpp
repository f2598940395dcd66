// The DDS settings of the parameter table (dds.*): which domain, which network, how
// often telemetry goes out. No DDS header here: the table includes it.
#pragma once

#include <cstdint>
#include <string>

namespace ahead::firmware {

struct DdsParams {
  uint32_t domain_id = 0;
  std::string interface;                      // a network interface name or address; empty: CycloneDDS's choice
  bool multicast = true;                      // off: discovery only through `peers` (unicast)
  std::string peers;                          // comma-separated addresses for unicast discovery, e.g. "127.0.0.1"
  int64_t telemetry_period_ns = 100'000'000;  // 10 Hz
};

}  // namespace ahead::firmware
