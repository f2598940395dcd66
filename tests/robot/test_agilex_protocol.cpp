// The base's CAN protocol: hand-computed frames, round trips, bad frames, and the DBC
// file in the repository decoding our encoder's frames exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "hal/agilex_protocol.hpp"

namespace ahead::hal::agilex {
namespace {

CanFrame frame_of(uint32_t id, std::initializer_list<uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.dlc = static_cast<uint8_t>(bytes.size());
  size_t i = 0;
  for (uint8_t b : bytes) f.data[i++] = b;
  return f;
}

TEST(AgilexProtocol, MotionCommandMatchesAHandComputedFrame) {
  // 0.5 m/s = 500 = 0x01F4, -0.3 rad/s = -300 = 0xFED4, counter 7.
  // checksum = 0x11 + 0x01 + 8 + (0x01 + 0xF4 + 0xFE + 0xD4 + 0 + 0 + 0x07) = 744 mod 256 = 0xE8.
  const CanFrame f = encode(MotionCommandFrame{to_milli(0.5), to_milli(-0.3), 7});
  EXPECT_EQ(f, frame_of(0x111, {0x01, 0xF4, 0xFE, 0xD4, 0x00, 0x00, 0x07, 0xE8}));
  // Zero, counter 0: only id and dlc: 0x11 + 0x01 + 8 = 0x1A.
  EXPECT_EQ(encode(MotionCommandFrame{0, 0, 0}), frame_of(0x111, {0, 0, 0, 0, 0, 0, 0, 0x1A}));
  // Counter 255, full reverse -32768 (0x8000), +32767 (0x7FFF):
  // 26 + 0x80 + 0x00 + 0x7F + 0xFF + 0xFF = 26 + 128 + 127 + 255 + 255 = 791 mod 256 = 0x17.
  EXPECT_EQ(encode(MotionCommandFrame{-32768, 32767, 255}),
            frame_of(0x111, {0x80, 0x00, 0x7F, 0xFF, 0, 0, 0xFF, 0x17}));
}

TEST(AgilexProtocol, OtherFramesMatchTheirLayout) {
  EXPECT_EQ(encode(ControlModeFrame{ControlMode::kCan}), frame_of(0x421, {0x01}));
  EXPECT_EQ(encode(ClearFaultsFrame{0}), frame_of(0x441, {0x00}));
  EXPECT_EQ(encode(SystemStateFrame{VehicleState::kFault, ControlMode::kCan, 252, kFaultLostContact, 9}),
            frame_of(0x211, {0x02, 0x01, 0x00, 0xFC, 0x02, 0x00, 0x00, 0x09}));
  EXPECT_EQ(encode(MotionStateFrame{-1, 1200}), frame_of(0x221, {0xFF, 0xFF, 0x04, 0xB0, 0, 0, 0, 0}));
  EXPECT_EQ(encode(OdometryFrame{-2, 0x01020304}), frame_of(0x311, {0xFF, 0xFF, 0xFF, 0xFE, 0x01, 0x02, 0x03, 0x04}));
}

TEST(AgilexProtocol, EveryFrameRoundTrips) {
  std::mt19937 rng(7);
  for (int i = 0; i < 2000; ++i) {
    const auto i16 = static_cast<int16_t>(rng());
    const auto j16 = static_cast<int16_t>(rng());
    const MotionCommandFrame c{i16, j16, static_cast<uint8_t>(rng())};
    MotionCommandFrame c2;
    ASSERT_EQ(decode(encode(c), c2), DecodeError::kNone);
    EXPECT_EQ(c2.linear_mmps, c.linear_mmps);
    EXPECT_EQ(c2.angular_mradps, c.angular_mradps);
    EXPECT_EQ(c2.counter, c.counter);
    const SystemStateFrame s{static_cast<VehicleState>(rng() % 3), static_cast<ControlMode>(rng() % 2),
                             static_cast<uint16_t>(rng()), static_cast<uint16_t>(rng()), static_cast<uint8_t>(rng())};
    SystemStateFrame s2;
    ASSERT_EQ(decode(encode(s), s2), DecodeError::kNone);
    EXPECT_EQ(s2.state, s.state);
    EXPECT_EQ(s2.mode, s.mode);
    EXPECT_EQ(s2.battery_dv, s.battery_dv);
    EXPECT_EQ(s2.fault_bits, s.fault_bits);
    EXPECT_EQ(s2.counter, s.counter);
    const MotionStateFrame m{i16, j16};
    MotionStateFrame m2;
    ASSERT_EQ(decode(encode(m), m2), DecodeError::kNone);
    EXPECT_EQ(m2.linear_mmps, m.linear_mmps);
    EXPECT_EQ(m2.angular_mradps, m.angular_mradps);
    const OdometryFrame o{static_cast<int32_t>(rng()), static_cast<int32_t>(rng())};
    OdometryFrame o2;
    ASSERT_EQ(decode(encode(o), o2), DecodeError::kNone);
    EXPECT_EQ(o2.left_mm, o.left_mm);
    EXPECT_EQ(o2.right_mm, o.right_mm);
  }
  ControlModeFrame mode;
  ASSERT_EQ(decode(encode(ControlModeFrame{ControlMode::kStandby}), mode), DecodeError::kNone);
  EXPECT_EQ(mode.mode, ControlMode::kStandby);
}

TEST(AgilexProtocol, BadFramesAreRejectedWithTheirReason) {
  MotionCommandFrame c;
  CanFrame f = encode(MotionCommandFrame{100, 0, 1});
  CanFrame bad = f;
  bad.data[0] ^= 0x01;  // one bit flipped: the checksum no longer matches
  EXPECT_EQ(decode(bad, c), DecodeError::kBadChecksum);
  bad = f;
  bad.dlc = 7;
  EXPECT_EQ(decode(bad, c), DecodeError::kWrongLength);
  bad = f;
  bad.id |= CanFrame::kExtendedFlag;  // extended 0x111 is someone else's frame
  EXPECT_EQ(decode(bad, c), DecodeError::kWrongId);
  bad = f;
  bad.id |= CanFrame::kRemoteFlag;
  EXPECT_EQ(decode(bad, c), DecodeError::kWrongId);
  bad = f;
  bad.id = 0x02041111;  // stray bits above a standard id's 11 (found by fuzzing): not 0x111
  EXPECT_EQ(decode(bad, c), DecodeError::kWrongId);
  SystemStateFrame s;
  EXPECT_EQ(decode(f, s), DecodeError::kWrongId);
  CanFrame state = encode(SystemStateFrame{});
  state.data[0] = 3;  // no such vehicle state
  EXPECT_EQ(decode(state, s), DecodeError::kBadValue);
  ControlModeFrame m;
  EXPECT_EQ(decode(frame_of(0x421, {0x02}), m), DecodeError::kBadValue);
  EXPECT_EQ(decode(frame_of(0x421, {}), m), DecodeError::kWrongLength);
}

TEST(AgilexProtocol, ToMilliRoundsSaturatesAndNeverPassesANan) {
  EXPECT_EQ(to_milli(0.0004), 0);
  EXPECT_EQ(to_milli(0.0006), 1);
  EXPECT_EQ(to_milli(-0.0006), -1);
  EXPECT_EQ(to_milli(100.0), std::numeric_limits<int16_t>::max());
  EXPECT_EQ(to_milli(-100.0), std::numeric_limits<int16_t>::min());
  EXPECT_EQ(to_milli(std::nan("")), 0);
  EXPECT_EQ(to_milli(std::numeric_limits<double>::infinity()), 0);
}

// ---- The DBC file (hal/agilex_base.dbc), read with a small independent parser ----

struct DbcSignal {
  int start_bit = 0, length = 0;
  bool big_endian = false, is_signed = false;
  double factor = 1, offset = 0;
};
struct DbcMessage {
  uint32_t id = 0;
  int dlc = 0;
  std::map<std::string, DbcSignal> signals;
};

std::map<std::string, DbcMessage> read_dbc(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::map<std::string, DbcMessage> out;
  DbcMessage* current = nullptr;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "BO_") {
      DbcMessage m;
      std::string name;
      char colon = 0;
      ls >> m.id >> name >> m.dlc;
      (void)colon;
      name.pop_back();  // "Name:" -> "Name"
      current = &(out[name] = m);
    } else if (tag == "SG_" && current != nullptr) {
      // SG_ name : start|length@order sign (factor,offset) [min|max] "unit" receiver
      std::string name, colon, layout, scale;
      ls >> name >> colon >> layout >> scale;
      DbcSignal s;
      char bar = 0, at = 0, order = 0, sign = 0;
      std::istringstream l(layout);
      l >> s.start_bit >> bar >> s.length >> at >> order >> sign;
      s.big_endian = order == '0';
      s.is_signed = sign == '-';
      char open = 0, comma = 0;
      std::istringstream sc(scale);
      sc >> open >> s.factor >> comma >> s.offset;
      current->signals[name] = s;
    }
  }
  return out;
}

// A signal's raw value as a CAN tool decodes it (DBC Motorola / Intel bit numbering).
int64_t dbc_raw(const CanFrame& f, const DbcSignal& s) {
  uint64_t raw = 0;
  int bit = s.start_bit;
  for (int i = 0; i < s.length; ++i) {
    const int byte = bit / 8, in_byte = bit % 8;
    const uint64_t value = (f.data[static_cast<size_t>(byte)] >> in_byte) & 1u;
    if (s.big_endian) {
      raw = (raw << 1) | value;  // MSB first
      bit = in_byte == 0 ? bit + 15 : bit - 1;
    } else {
      raw |= value << i;
      ++bit;
    }
  }
  if (s.is_signed && (raw >> (s.length - 1)) & 1u) return static_cast<int64_t>(raw) - (int64_t{1} << s.length);
  return static_cast<int64_t>(raw);
}

double dbc_value(const CanFrame& f, const DbcSignal& s) {
  return static_cast<double>(dbc_raw(f, s)) * s.factor + s.offset;
}

TEST(AgilexProtocol, TheDbcFileDecodesOurFramesExactly) {
  const auto dbc = read_dbc(std::string(AHEAD_SOURCE_DIR) + "/hal/agilex_base.dbc");
  ASSERT_EQ(dbc.size(), 6u);
  const auto& cmd = dbc.at("MotionCommand");
  const auto& state = dbc.at("SystemState");
  const auto& motion = dbc.at("MotionState");
  const auto& odo = dbc.at("Odometry");
  EXPECT_EQ(dbc.at("ControlMode").id, kControlModeId);
  EXPECT_EQ(dbc.at("ClearFaults").id, kClearFaultsId);
  EXPECT_EQ(cmd.id, kMotionCommandId);
  EXPECT_EQ(state.id, kSystemStateId);
  EXPECT_EQ(motion.id, kMotionStateId);
  EXPECT_EQ(odo.id, kOdometryId);

  std::mt19937 rng(11);
  for (int i = 0; i < 500; ++i) {
    const MotionCommandFrame c{static_cast<int16_t>(rng()), static_cast<int16_t>(rng()), static_cast<uint8_t>(rng())};
    const CanFrame f = encode(c);
    EXPECT_EQ(f.dlc, cmd.dlc);
    EXPECT_DOUBLE_EQ(dbc_value(f, cmd.signals.at("linear_speed")), c.linear_mmps * 0.001);
    EXPECT_DOUBLE_EQ(dbc_value(f, cmd.signals.at("angular_rate")), c.angular_mradps * 0.001);
    EXPECT_EQ(dbc_raw(f, cmd.signals.at("counter")), c.counter);
    EXPECT_EQ(dbc_raw(f, cmd.signals.at("checksum")), checksum(f));
    EXPECT_EQ(dbc_raw(f, cmd.signals.at("reserved")), 0);

    const SystemStateFrame s{static_cast<VehicleState>(rng() % 3), static_cast<ControlMode>(rng() % 2),
                             static_cast<uint16_t>(rng()), static_cast<uint16_t>(rng()), static_cast<uint8_t>(rng())};
    const CanFrame g = encode(s);
    EXPECT_EQ(g.dlc, state.dlc);
    EXPECT_EQ(dbc_raw(g, state.signals.at("vehicle_state")), static_cast<int>(s.state));
    EXPECT_EQ(dbc_raw(g, state.signals.at("control_mode")), static_cast<int>(s.mode));
    EXPECT_DOUBLE_EQ(dbc_value(g, state.signals.at("battery_voltage")), s.battery_dv * 0.1);
    EXPECT_EQ(dbc_raw(g, state.signals.at("fault_bits")), s.fault_bits);
    EXPECT_EQ(dbc_raw(g, state.signals.at("counter")), s.counter);

    const MotionStateFrame m{static_cast<int16_t>(rng()), static_cast<int16_t>(rng())};
    const CanFrame h = encode(m);
    EXPECT_DOUBLE_EQ(dbc_value(h, motion.signals.at("linear_speed")), m.linear_mmps * 0.001);
    EXPECT_DOUBLE_EQ(dbc_value(h, motion.signals.at("angular_rate")), m.angular_mradps * 0.001);

    const OdometryFrame o{static_cast<int32_t>(rng()), static_cast<int32_t>(rng())};
    const CanFrame k = encode(o);
    EXPECT_EQ(dbc_raw(k, odo.signals.at("left_wheel")), o.left_mm);
    EXPECT_EQ(dbc_raw(k, odo.signals.at("right_wheel")), o.right_mm);
  }
  const CanFrame mode = encode(ControlModeFrame{ControlMode::kCan});
  EXPECT_EQ(dbc_raw(mode, dbc.at("ControlMode").signals.at("mode")), 1);
  EXPECT_EQ(mode.dlc, dbc.at("ControlMode").dlc);
}

}  // namespace
}  // namespace ahead::hal::agilex
