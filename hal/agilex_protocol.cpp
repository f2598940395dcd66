#include "hal/agilex_protocol.hpp"

#include <cmath>
#include <limits>

namespace ahead::hal::agilex {
namespace {

CanFrame blank(uint32_t id, uint8_t dlc) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}

void put_u16(CanFrame& f, int at, uint16_t v) {
  f.data[static_cast<size_t>(at)] = static_cast<uint8_t>(v >> 8);
  f.data[static_cast<size_t>(at) + 1] = static_cast<uint8_t>(v & 0xFF);
}
void put_u32(CanFrame& f, int at, uint32_t v) {
  put_u16(f, at, static_cast<uint16_t>(v >> 16));
  put_u16(f, at + 2, static_cast<uint16_t>(v & 0xFFFF));
}
uint16_t get_u16(const CanFrame& f, int at) {
  return static_cast<uint16_t>((f.data[static_cast<size_t>(at)] << 8) | f.data[static_cast<size_t>(at) + 1]);
}
uint32_t get_u32(const CanFrame& f, int at) {
  return (static_cast<uint32_t>(get_u16(f, at)) << 16) | get_u16(f, at + 2);
}

// Only our standard data frames: an extended, remote or error frame with the same low
// bits is someone else's.
DecodeError check(const CanFrame& f, uint32_t id, uint8_t dlc) {
  // Exactly the id: no flags, and no stray bits above a standard frame's 11 (possible over
  // UDP; found by fuzzing).
  if (f.id != id) return DecodeError::kWrongId;
  return f.dlc == dlc ? DecodeError::kNone : DecodeError::kWrongLength;
}

}  // namespace

uint8_t checksum(const CanFrame& frame) noexcept {
  const uint32_t id = frame.identifier();
  uint32_t sum = (id & 0xFF) + (id >> 8) + frame.dlc;
  for (int i = 0; i + 1 < frame.dlc && i < 8; ++i) sum += frame.data[static_cast<size_t>(i)];
  return static_cast<uint8_t>(sum & 0xFF);
}

int16_t to_milli(double value) noexcept {
  if (!std::isfinite(value)) return 0;
  const double milli = std::round(value * 1e3);
  if (milli >= std::numeric_limits<int16_t>::max()) return std::numeric_limits<int16_t>::max();
  if (milli <= std::numeric_limits<int16_t>::min()) return std::numeric_limits<int16_t>::min();
  return static_cast<int16_t>(milli);
}

CanFrame encode(const ControlModeFrame& f) noexcept {
  CanFrame c = blank(kControlModeId, 1);
  c.data[0] = static_cast<uint8_t>(f.mode);
  return c;
}

CanFrame encode(const MotionCommandFrame& f) noexcept {
  CanFrame c = blank(kMotionCommandId, 8);
  put_u16(c, 0, static_cast<uint16_t>(f.linear_mmps));
  put_u16(c, 2, static_cast<uint16_t>(f.angular_mradps));
  c.data[6] = f.counter;
  c.data[7] = checksum(c);
  return c;
}

CanFrame encode(const SystemStateFrame& f) noexcept {
  CanFrame c = blank(kSystemStateId, 8);
  c.data[0] = static_cast<uint8_t>(f.state);
  c.data[1] = static_cast<uint8_t>(f.mode);
  put_u16(c, 2, f.battery_dv);
  put_u16(c, 4, f.fault_bits);
  c.data[7] = f.counter;
  return c;
}

CanFrame encode(const MotionStateFrame& f) noexcept {
  CanFrame c = blank(kMotionStateId, 8);
  put_u16(c, 0, static_cast<uint16_t>(f.linear_mmps));
  put_u16(c, 2, static_cast<uint16_t>(f.angular_mradps));
  return c;
}

CanFrame encode(const OdometryFrame& f) noexcept {
  CanFrame c = blank(kOdometryId, 8);
  put_u32(c, 0, static_cast<uint32_t>(f.left_mm));
  put_u32(c, 4, static_cast<uint32_t>(f.right_mm));
  return c;
}

CanFrame encode(const ClearFaultsFrame& f) noexcept {
  CanFrame c = blank(kClearFaultsId, 1);
  c.data[0] = f.which;
  return c;
}

const char* decode_error_name(DecodeError error) {
  switch (error) {
    case DecodeError::kNone: return "ok";
    case DecodeError::kWrongId: return "wrong id";
    case DecodeError::kWrongLength: return "wrong length";
    case DecodeError::kBadChecksum: return "bad checksum";
    case DecodeError::kBadValue: return "value out of range";
  }
  return "?";
}

DecodeError decode(const CanFrame& frame, ControlModeFrame& out) noexcept {
  if (DecodeError e = check(frame, kControlModeId, 1); e != DecodeError::kNone) return e;
  if (frame.data[0] > 1) return DecodeError::kBadValue;
  out.mode = static_cast<ControlMode>(frame.data[0]);
  return DecodeError::kNone;
}

DecodeError decode(const CanFrame& frame, MotionCommandFrame& out) noexcept {
  if (DecodeError e = check(frame, kMotionCommandId, 8); e != DecodeError::kNone) return e;
  if (frame.data[7] != checksum(frame)) return DecodeError::kBadChecksum;
  out.linear_mmps = static_cast<int16_t>(get_u16(frame, 0));
  out.angular_mradps = static_cast<int16_t>(get_u16(frame, 2));
  out.counter = frame.data[6];
  return DecodeError::kNone;
}

DecodeError decode(const CanFrame& frame, SystemStateFrame& out) noexcept {
  if (DecodeError e = check(frame, kSystemStateId, 8); e != DecodeError::kNone) return e;
  if (frame.data[0] > 2 || frame.data[1] > 1) return DecodeError::kBadValue;
  out.state = static_cast<VehicleState>(frame.data[0]);
  out.mode = static_cast<ControlMode>(frame.data[1]);
  out.battery_dv = get_u16(frame, 2);
  out.fault_bits = get_u16(frame, 4);
  out.counter = frame.data[7];
  return DecodeError::kNone;
}

DecodeError decode(const CanFrame& frame, MotionStateFrame& out) noexcept {
  if (DecodeError e = check(frame, kMotionStateId, 8); e != DecodeError::kNone) return e;
  out.linear_mmps = static_cast<int16_t>(get_u16(frame, 0));
  out.angular_mradps = static_cast<int16_t>(get_u16(frame, 2));
  return DecodeError::kNone;
}

DecodeError decode(const CanFrame& frame, OdometryFrame& out) noexcept {
  if (DecodeError e = check(frame, kOdometryId, 8); e != DecodeError::kNone) return e;
  out.left_mm = static_cast<int32_t>(get_u32(frame, 0));
  out.right_mm = static_cast<int32_t>(get_u32(frame, 4));
  return DecodeError::kNone;
}

DecodeError decode(const CanFrame& frame, ClearFaultsFrame& out) noexcept {
  if (DecodeError e = check(frame, kClearFaultsId, 1); e != DecodeError::kNone) return e;
  out.which = frame.data[0];
  return DecodeError::kNone;
}

}  // namespace ahead::hal::agilex
