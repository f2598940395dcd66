#include "hal/can_open.hpp"

#include <net/if.h>

#include <charconv>
#include <string_view>
#include <system_error>

#include "hal/can_udp.hpp"
#include "hal/socketcan.hpp"

namespace ahead::hal {

namespace {

constexpr const char* kAcceptedForms =
    "accepted: socketcan:IFNAME (e.g. socketcan:can0) or udp:LOCAL_PORT:HOST:PORT (e.g. udp:20001:127.0.0.1:20000)";

std::string bad_spec(const std::string& spec, const std::string& why) {
  return "bad CAN bus '" + spec + "': " + why + "; " + kAcceptedForms;
}

// Decimal 0..65535, digits only (no sign, no spaces).
bool parse_port(std::string_view text, uint16_t& port) {
  if (text.empty() || text.size() > 5) return false;
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || end != text.data() + text.size() || value > 65535) return false;
  port = static_cast<uint16_t>(value);
  return true;
}

std::unique_ptr<CanBus> open_socketcan(const std::string& spec, std::string_view ifname,
                                       std::span<const CanFilter> filters, std::string& error) {
  if (ifname.empty() || ifname.size() >= IFNAMSIZ) {
    error = bad_spec(spec, "the interface name must have 1 to " + std::to_string(IFNAMSIZ - 1) + " characters");
    return nullptr;
  }
  if (!SocketCanBus::kernel_has_can()) {
    error =
        "CAN bus '" + spec + "': this kernel has no SocketCAN (AF_CAN); use udp:LOCAL_PORT:HOST:PORT with cannelloni";
    return nullptr;
  }
  auto bus = std::make_unique<SocketCanBus>();
  std::string why;
  if (!bus->open(std::string(ifname).c_str(), filters, &why)) {
    error = "CAN bus '" + spec + "': " + why;
    return nullptr;
  }
  return bus;
}

std::unique_ptr<CanBus> open_udp(const std::string& spec, std::string_view rest, std::span<const CanFilter> filters,
                                 std::string& error) {
  // LOCAL_PORT:HOST:PORT; HOST may hold colons (IPv6), so split at the first and last.
  const size_t first = rest.find(':');
  const size_t last = rest.rfind(':');
  if (first == std::string_view::npos || first == last) {
    error = bad_spec(spec, "udp needs LOCAL_PORT:HOST:PORT");
    return nullptr;
  }
  uint16_t local_port = 0;
  uint16_t remote_port = 0;
  if (!parse_port(rest.substr(0, first), local_port)) {
    error = bad_spec(spec, "LOCAL_PORT '" + std::string(rest.substr(0, first)) + "' is not a number 0..65535");
    return nullptr;
  }
  if (!parse_port(rest.substr(last + 1), remote_port) || remote_port == 0) {
    error = bad_spec(spec, "PORT '" + std::string(rest.substr(last + 1)) + "' is not a number 1..65535");
    return nullptr;
  }
  std::string_view host = rest.substr(first + 1, last - first - 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty()) {
    error = bad_spec(spec, "HOST is empty");
    return nullptr;
  }
  auto bus = std::make_unique<UdpCanBus>();
  std::string why;
  if (!bus->open(local_port, std::string(host).c_str(), remote_port, filters, &why)) {
    error = "CAN bus '" + spec + "': " + why;
    return nullptr;
  }
  return bus;
}

}  // namespace

std::unique_ptr<CanBus> open_can_bus(const std::string& spec, std::span<const CanFilter> filters, std::string& error) {
  if (filters.size() > static_cast<size_t>(kMaxCanFilters)) {
    error = "CAN bus '" + spec + "': more than " + std::to_string(kMaxCanFilters) + " filters";
    return nullptr;
  }
  const std::string_view view(spec);
  const size_t colon = view.find(':');
  if (colon == std::string_view::npos) {
    error = bad_spec(spec, "no scheme");
    return nullptr;
  }
  const std::string_view scheme = view.substr(0, colon);
  const std::string_view rest = view.substr(colon + 1);
  if (scheme == "socketcan") return open_socketcan(spec, rest, filters, error);
  if (scheme == "udp") return open_udp(spec, rest, filters, error);
  error = bad_spec(spec, "unknown scheme '" + std::string(scheme) + "'");
  return nullptr;
}

}  // namespace ahead::hal
