// open_can_bus: every malformed spec is refused with an error that names it and the
// accepted forms; good specs open.
#include <gtest/gtest.h>

#include <string>

#include "hal/can_open.hpp"
#include "hal/can_udp.hpp"
#include "hal/socketcan.hpp"

namespace ahead::hal {
namespace {

TEST(OpenCanBus, BadSpecsAreRefusedWithTheSpecAndTheAcceptedForms) {
  for (const std::string spec :
       {"", "can0", "foo:bar", "SocketCAN:can0", "socketcan:", "socketcan:an_interface_name_too_long",
        "udp:", "udp:20001", "udp:20001:127.0.0.1", "udp:x:127.0.0.1:20000", "udp:-1:127.0.0.1:20000",
        "udp:70000:127.0.0.1:20000", "udp:20001:127.0.0.1:0", "udp:20001:127.0.0.1:", "udp:20001:127.0.0.1:2x",
        "udp:20001::20000", "udp: 20001:127.0.0.1:20000"}) {
    std::string error;
    EXPECT_EQ(open_can_bus(spec, {}, error), nullptr) << spec;
    EXPECT_NE(error.find("'" + spec + "'"), std::string::npos) << spec << " -> " << error;
    EXPECT_NE(error.find("socketcan:IFNAME"), std::string::npos) << error;
    EXPECT_NE(error.find("udp:LOCAL_PORT:HOST:PORT"), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
}

TEST(OpenCanBus, UnresolvableHostIsNamed) {
  std::string error;
  EXPECT_EQ(open_can_bus("udp:0:no.such.host.invalid:20000", {}, error), nullptr);
  EXPECT_NE(error.find("no.such.host.invalid"), std::string::npos) << error;
}

TEST(OpenCanBus, GoodUdpSpecOpens) {
  std::string error;
  const std::unique_ptr<CanBus> bus = open_can_bus("udp:0:127.0.0.1:20000", {}, error);
  ASSERT_NE(bus, nullptr) << error;
  EXPECT_EQ(std::string(bus->name()).rfind("udp:", 0), 0u) << bus->name();
  EXPECT_NE(dynamic_cast<UdpCanBus*>(bus.get())->local_port(), 0);
}

TEST(OpenCanBus, TooManyFiltersAreRefused) {
  const std::array<CanFilter, kMaxCanFilters + 1> many{};
  std::string error;
  EXPECT_EQ(open_can_bus("udp:0:127.0.0.1:20000", many, error), nullptr);
  EXPECT_NE(error.find("filters"), std::string::npos) << error;
}

TEST(OpenCanBus, SocketCanWithoutAfCanSaysSo) {
  std::string error;
  const std::unique_ptr<CanBus> bus = open_can_bus("socketcan:vcan0", {}, error);
  if (SocketCanBus::kernel_has_can()) {
    if (bus == nullptr) {
      EXPECT_NE(error.find("vcan0"), std::string::npos) << error;  // e.g. no vcan0
    }
    GTEST_SKIP() << "this kernel has SocketCAN; the no-AF_CAN message is not reachable here";
  }
  EXPECT_EQ(bus, nullptr);
  EXPECT_NE(error.find("this kernel has no SocketCAN (AF_CAN); use udp:"), std::string::npos) << error;
  EXPECT_NE(error.find("socketcan:vcan0"), std::string::npos) << error;
}

}  // namespace
}  // namespace ahead::hal
