// open_can_bus: the one place that turns a configuration string into a CAN backend.
//   socketcan:IFNAME              a SocketCAN interface (can0, vcan0)
//   udp:LOCAL_PORT:HOST:PORT      CAN over UDP in cannelloni's format (hal/can_udp.hpp);
//                                 LOCAL_PORT 0 picks a free port; HOST may be an IPv6
//                                 address in brackets ([::1])
// Set-up only (allocates, may block on name resolution).
#pragma once

#include <memory>
#include <span>
#include <string>

#include "hal/can.hpp"

namespace ahead::hal {

// nullptr and a one-line error (naming the spec and the accepted forms) when the spec
// is malformed or the bus cannot be opened.
std::unique_ptr<CanBus> open_can_bus(const std::string& spec, std::span<const CanFilter> filters, std::string& error);

}  // namespace ahead::hal
