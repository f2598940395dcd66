// The robot base's CAN frames (hal/agilex_protocol.hpp), every decoder on every input:
// a frame decodes or is refused with a named reason; a decoded frame has the decoder's
// exact id and length, and encodes to a frame that decodes and encodes to the same frame
// again (compared as frames: the decoded structs have padding).
#include <cstdint>
#include <cstring>

#include "fuzz/fuzz_check.hpp"
#include "hal/agilex_protocol.hpp"

namespace {

template <class Frame>
void check(const ahead::hal::CanFrame& frame) {
  using namespace ahead::hal::agilex;
  Frame out{};
  const DecodeError e = decode(frame, out);
  FUZZ_CHECK(e <= DecodeError::kBadValue, "unknown decode error");
  FUZZ_CHECK(decode_error_name(e)[0] != '\0', "unnamed decode error");
  if (e != DecodeError::kNone) return;
  const ahead::hal::CanFrame encoded = encode(out);
  FUZZ_CHECK(encoded.id == frame.id && encoded.dlc == frame.dlc, "decoded a frame of another id or length");
  Frame again{};
  FUZZ_CHECK(decode(encoded, again) == DecodeError::kNone, "a decoded frame does not re-encode");
  FUZZ_CHECK(encode(again) == encoded, "the round trip changed a value");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ahead::hal::agilex;
  if (size < 5) return 0;
  ahead::hal::CanFrame frame;
  std::memcpy(&frame.id, data, 4);
  frame.dlc = data[4] % 16;  // a length past 8 must be refused, not read
  std::memcpy(frame.data.data(), data + 5, std::min<size_t>(size - 5, frame.data.size()));
  if (frame.dlc > 8) frame.dlc = 8 + (data[4] & 1);  // 8 or 9
  check<ControlModeFrame>(frame);
  check<MotionCommandFrame>(frame);
  check<SystemStateFrame>(frame);
  check<MotionStateFrame>(frame);
  check<OdometryFrame>(frame);
  check<ClearFaultsFrame>(frame);
  return 0;
}
