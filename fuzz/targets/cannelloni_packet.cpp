// CAN over UDP in cannelloni's format (hal/can_udp.hpp). Accepted: count frames that
// decode one after another to the datagram's end, each classic CAN (dlc <= 8).
#include <cstdint>
#include <span>

#include "fuzz/fuzz_check.hpp"
#include "hal/can_udp.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::hal;
  const std::span<const uint8_t> datagram(data, size);
  uint16_t count = 0;
  if (!cannelloni::validate_packet(datagram, count)) return 0;
  size_t offset = cannelloni::kHeaderBytes;
  for (uint16_t i = 0; i < count; ++i) {
    CanFrame frame;
    const size_t next = cannelloni::decode_frame(datagram, offset, frame);
    FUZZ_CHECK(next > offset && next <= size, "a frame runs past the datagram");
    FUZZ_CHECK(frame.dlc <= 8, "CAN FD in an accepted packet");
    offset = next;
  }
  FUZZ_CHECK(offset == size, "bytes after the last frame");
  return 0;
}
