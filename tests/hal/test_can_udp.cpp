// UdpCanBus and its cannelloni codec: bytes checked against the format as written in
// cannelloni's doc/udp_format.md and parser.cpp, two buses on 127.0.0.1, malformed
// datagrams, an unreachable peer. (Simulated loss: tests/sim/test_lossy_can_bus.cpp.)
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "hal/can_udp.hpp"
#include "rt/clock.hpp"
#include "rt/time.hpp"

namespace ahead::hal {
namespace {

using rt::StatusCode;
using Bytes = std::vector<uint8_t>;

constexpr int64_t kFarDeadlineNs = INT64_MAX;

CanFrame frame_of(uint32_t id, uint8_t dlc, uint8_t first_byte = 0) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  if (!f.remote()) {
    for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(first_byte + i);
  }
  return f;
}

// Polls until a frame arrives (loopback delivery is quick but not synchronous).
rt::Status receive_within(CanBus& bus, CanRxFrame& out, int timeout_ms = 2000) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  rt::Status status;
  while ((status = bus.receive(out)).code() == StatusCode::kUnavailable && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return status;
}

// A plain UDP socket on 127.0.0.1 standing in for cannelloni.
struct RawPeer {
  RawPeer() {
    fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    EXPECT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
    port = ntohs(a.sin_port);
  }
  ~RawPeer() { ::close(fd); }
  RawPeer(const RawPeer&) = delete;
  RawPeer& operator=(const RawPeer&) = delete;

  void send_to(uint16_t to_port, const Bytes& bytes) const {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(to_port);
    ASSERT_EQ(sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&a), sizeof a),
              static_cast<ssize_t>(bytes.size()));
  }
  Bytes receive(int timeout_ms = 2000) const {
    std::array<uint8_t, 2048> buf{};
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < until) {
      const ssize_t n = recv(fd, buf.data(), buf.size(), MSG_DONTWAIT);
      if (n >= 0) return Bytes(buf.begin(), buf.begin() + n);
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return {};
  }

  int fd = -1;
  uint16_t port = 0;
};

// Two buses on ephemeral ports that send to each other.
struct UdpPair {
  UdpPair() {
    std::string error;
    EXPECT_TRUE(a.open(0, "127.0.0.1", 9, {}, &error).is_ok()) << error;  // 9: a placeholder until b is open
    EXPECT_TRUE(b.open(0, "127.0.0.1", a.local_port(), {}, &error).is_ok()) << error;
    EXPECT_TRUE(a.connect_to("127.0.0.1", b.local_port(), &error).is_ok()) << error;
  }
  UdpCanBus a;
  UdpCanBus b;
};

// --- the codec, against bytes written from the format description -------------------

TEST(Cannelloni, EncoderWritesTheDocumentedBytes) {
  const std::array<CanFrame, 3> frames{frame_of(0x123, 3, 0x11), frame_of(CanFrame::kExtendedFlag | 0x12345678, 0),
                                       frame_of(CanFrame::kRemoteFlag | 0x7FF, 4)};
  std::array<uint8_t, 64> out{};
  const size_t n = cannelloni::encode_packet(frames, 0xA5, out);
  const Bytes expected{
      2,    0,    0xA5, 0x00, 0x03,                    // version 2, DATA, seq_no, count (big-endian)
      0x00, 0x00, 0x01, 0x23, 3,    0x11, 0x12, 0x13,  // standard id, len 3, data
      0x92, 0x34, 0x56, 0x78, 0,                       // extended: EFF flag in the id's top bit, len 0
      0x40, 0x00, 0x07, 0xFF, 4,                       // remote: RTR flag, len = dlc 4, no data section
  };
  ASSERT_EQ(n, expected.size());
  EXPECT_EQ(Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n)), expected);
}

TEST(Cannelloni, HandBuiltDatagramDecodes) {
  const Bytes datagram{2, 0, 7, 0, 2, 0x80, 0x00, 0x01, 0x00, 8,    1, 2,
                       3, 4, 5, 6, 7, 8,    0x00, 0x00, 0x00, 0x42, 1, 0xEE};
  uint16_t count = 0;
  ASSERT_TRUE(cannelloni::validate_packet(datagram, count));
  ASSERT_EQ(count, 2);
  CanFrame f;
  size_t at = cannelloni::decode_frame(datagram, cannelloni::kHeaderBytes, f);
  EXPECT_EQ(f, frame_of(CanFrame::kExtendedFlag | 0x100, 8, 1));
  at = cannelloni::decode_frame(datagram, at, f);
  EXPECT_EQ(f, frame_of(0x42, 1, 0xEE));
  EXPECT_EQ(at, datagram.size());
}

TEST(Cannelloni, EmptyPacketIsValidAndHoldsNothing) {
  uint16_t count = 99;
  EXPECT_TRUE(cannelloni::validate_packet(Bytes{2, 0, 0, 0, 0}, count));
  EXPECT_EQ(count, 0);
}

TEST(Cannelloni, MalformedDatagramsAreRejected) {
  const Bytes good{2, 0, 1, 0, 1, 0, 0, 0, 0x10, 2, 0xAA, 0xBB};
  uint16_t count = 0;
  ASSERT_TRUE(cannelloni::validate_packet(good, count));
  auto with = [&](size_t index, uint8_t value) {
    Bytes b = good;
    b[index] = value;
    return b;
  };
  const std::vector<std::pair<const char*, Bytes>> bad{
      {"empty", {}},
      {"short header", {2, 0, 1, 0}},
      {"version 1", with(0, 1)},
      {"op code ACK", with(1, 1)},
      {"count 2, one frame", with(4, 2)},
      {"count 0, one frame (trailing bytes)", with(4, 0)},
      {"truncated data", Bytes(good.begin(), good.end() - 1)},
      {"truncated frame header", Bytes(good.begin(), good.begin() + 8)},
      {"trailing byte",
       [&] {
         Bytes b = good;
         b.push_back(0);
         return b;
       }()},
      {"dlc 9",
       [&] {
         Bytes b = with(9, 9);
         b.push_back(0);
         b.push_back(0);
         b.insert(b.end(), 5, 0);
         return b;
       }()},
      {"CAN FD frame", Bytes{2, 0, 1, 0, 1, 0, 0, 0, 0x10, 0x80 | 2, 0x00, 0xAA, 0xBB}},
  };
  for (const auto& [what, bytes] : bad) EXPECT_FALSE(cannelloni::validate_packet(bytes, count)) << what;
}

TEST(Cannelloni, EncodeRefusesWhatDoesNotFitOrIsNotClassic) {
  std::array<uint8_t, 8> small{};
  const CanFrame f = frame_of(0x1, 8);
  EXPECT_EQ(cannelloni::encode_packet({&f, 1}, 0, small), 0u);
  std::array<uint8_t, 64> out{};
  const CanFrame bad = frame_of(0x1, 9);
  EXPECT_EQ(cannelloni::encode_packet({&bad, 1}, 0, out), 0u);
}

// --- the bus over real sockets ------------------------------------------------------

TEST(UdpCanBus, TwoBusesExchangeFramesBitIdentical) {
  UdpPair p;
  EXPECT_NE(p.a.local_port(), 0);
  EXPECT_NE(p.b.local_port(), 0);
  std::vector<CanFrame> frames;
  for (uint8_t dlc = 0; dlc <= 8; ++dlc) {
    frames.push_back(frame_of(0x100u + dlc, dlc, static_cast<uint8_t>(dlc * 16)));
    frames.push_back(frame_of(CanFrame::kExtendedFlag | (0x1ABCDE00u + dlc), dlc, static_cast<uint8_t>(0xF0 - dlc)));
  }
  frames.push_back(frame_of(CanFrame::kRemoteFlag | 0x555, 6));
  frames.push_back(frame_of(CanFrame::kExtendedFlag | CanFrame::kRemoteFlag | 0x1FFFFFFF, 0));

  for (UdpCanBus* from : {&p.a, &p.b}) {
    UdpCanBus& to = from == &p.a ? p.b : p.a;
    const int64_t before_ns = rt::monotonic_now_ns();
    for (const CanFrame& f : frames) ASSERT_TRUE(from->send(f, kFarDeadlineNs).is_ok());
    int64_t previous_ns = 0;
    for (const CanFrame& f : frames) {
      CanRxFrame in;
      ASSERT_TRUE(receive_within(to, in).is_ok());
      EXPECT_EQ(in.frame, f);
      EXPECT_GE(in.stamp_ns, before_ns - rt::ms_to_ns(2));
      EXPECT_LE(in.stamp_ns, rt::monotonic_now_ns());
      // Each stamp is converted from CLOCK_REALTIME with an offset sampled at its read, so
      // datagrams microseconds apart may be a little out of order; never by much.
      EXPECT_GE(in.stamp_ns, previous_ns - rt::us_to_ns(200));
      previous_ns = in.stamp_ns;
    }
    EXPECT_EQ(from->stats().tx_frames, frames.size());
    EXPECT_EQ(to.stats().rx_frames, frames.size());
    EXPECT_EQ(to.stats().rx_errors, 0u);
  }
  EXPECT_NE(std::string(p.a.name()).find("udp:"), std::string::npos);
}

TEST(UdpCanBus, HandBuiltDatagramFromCannelloniAndOurBytesMatchIt) {
  RawPeer cannelloni_side;
  UdpCanBus bus;
  std::string error;
  ASSERT_TRUE(bus.open(0, "127.0.0.1", cannelloni_side.port, {}, &error).is_ok()) << error;

  // Two frames in one datagram, as cannelloni batches them.
  cannelloni_side.send_to(bus.local_port(), Bytes{2,    0,    0,    0,    2,    0x00, 0x00, 0x02, 0x01, 2, 0xDE,
                                                  0xAD, 0x9F, 0xFF, 0xFF, 0xFF, 4,    1,    2,    3,    4});
  CanRxFrame in;
  ASSERT_TRUE(receive_within(bus, in).is_ok());
  CanFrame first = frame_of(0x201, 2);
  first.data[0] = 0xDE;
  first.data[1] = 0xAD;
  EXPECT_EQ(in.frame, first);
  ASSERT_TRUE(receive_within(bus, in).is_ok());
  EXPECT_EQ(in.frame, frame_of(CanFrame::kExtendedFlag | 0x1FFFFFFF, 4, 1));
  EXPECT_EQ(bus.stats().rx_frames, 2u);

  // Ours: one datagram per frame, seq_no counting up from 0.
  ASSERT_TRUE(bus.send(frame_of(0x321, 3, 0x0A), kFarDeadlineNs).is_ok());
  ASSERT_TRUE(bus.send(frame_of(CanFrame::kRemoteFlag | 0x10, 2), kFarDeadlineNs).is_ok());
  EXPECT_EQ(cannelloni_side.receive(), (Bytes{2, 0, 0, 0, 1, 0x00, 0x00, 0x03, 0x21, 3, 0x0A, 0x0B, 0x0C}));
  EXPECT_EQ(cannelloni_side.receive(), (Bytes{2, 0, 1, 0, 1, 0x40, 0x00, 0x00, 0x10, 2}));
}

TEST(UdpCanBus, MalformedDatagramsAreDroppedWholeAndCounted) {
  RawPeer peer;
  UdpCanBus bus;
  ASSERT_TRUE(bus.open(0, "127.0.0.1", peer.port, {}, nullptr).is_ok());
  peer.send_to(bus.local_port(), Bytes{1, 0, 0, 0, 1, 0, 0, 0, 1, 0});                             // version 1
  peer.send_to(bus.local_port(), Bytes{2, 0, 0, 0, 2, 0, 0, 0, 1, 1, 0xAA});                       // count 2, one frame
  peer.send_to(bus.local_port(), Bytes{2, 0, 0, 0, 1, 0, 0, 0, 1, 0x82, 0, 1, 2});                 // CAN FD
  peer.send_to(bus.local_port(), Bytes{2, 0, 0, 0, 1, 0, 0, 0, 1, 9, 1, 2, 3, 4, 5, 6, 7, 8, 9});  // dlc 9
  peer.send_to(bus.local_port(), Bytes{2, 0, 0, 0, 2, 0, 0, 0, 1, 1, 0xAA, 0, 0, 0});  // 2nd frame truncated
  peer.send_to(bus.local_port(), Bytes{2, 0});                                         // short
  peer.send_to(bus.local_port(), Bytes{2, 0, 0, 0, 1, 0, 0, 0, 0x77, 1, 0x55});        // good
  CanRxFrame in;
  ASSERT_TRUE(receive_within(bus, in).is_ok());
  EXPECT_EQ(in.frame, frame_of(0x77, 1, 0x55));
  EXPECT_EQ(bus.stats().rx_errors, 6u);
  EXPECT_EQ(bus.stats().rx_frames, 1u);  // in particular nothing from the half-good datagram
}

TEST(UdpCanBus, OnlyTheConnectedPeerIsHeard) {
  RawPeer peer;
  RawPeer stranger;
  UdpCanBus bus;
  ASSERT_TRUE(bus.open(0, "127.0.0.1", peer.port, {}, nullptr).is_ok());
  stranger.send_to(bus.local_port(), Bytes{2, 0, 0, 0, 1, 0, 0, 0, 0x66, 0});
  peer.send_to(bus.local_port(), Bytes{2, 0, 0, 0, 1, 0, 0, 0, 0x77, 0});
  CanRxFrame in;
  ASSERT_TRUE(receive_within(bus, in).is_ok());
  EXPECT_EQ(in.frame.id, 0x77u);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(bus.receive(in).code(), StatusCode::kUnavailable);
}

TEST(UdpCanBus, SoftwareFilterAndErrorFrames) {
  RawPeer peer;
  UdpCanBus bus;
  const std::array<CanFilter, 1> filters{CanFilter{0x100, 0x700}};  // standard ids 0x100..0x1FF
  ASSERT_TRUE(bus.open(0, "127.0.0.1", peer.port, filters, nullptr).is_ok());
  // A bus-off error frame (CAN_ERR_FLAG | CAN_ERR_BUSOFF, dlc 8), one filtered frame, one wanted.
  peer.send_to(bus.local_port(), Bytes{2,    0,    0,    0,    3, 0x20, 0x00, 0x00, 0x40, 8, 0, 0, 0, 0, 0, 0, 0, 0,  //
                                       0x00, 0x00, 0x02, 0x00, 0, 0x00, 0x00, 0x01, 0x80, 0});
  CanRxFrame in;
  ASSERT_TRUE(receive_within(bus, in).is_ok());
  EXPECT_EQ(in.frame.id, 0x180u);
  EXPECT_EQ(bus.stats().error_frames, 1u);
  EXPECT_EQ(bus.stats().bus_off_events, 1u);
  EXPECT_EQ(bus.stats().rx_filtered, 1u);
  EXPECT_FALSE(bus.bus_off());  // the data frames after it cleared it
}

TEST(UdpCanBus, NobodyListeningIsReported) {
  uint16_t free_port = 0;
  {
    RawPeer gone;  // bound, read its port, closed: nobody listens there now
    free_port = gone.port;
  }
  UdpCanBus bus;
  ASSERT_TRUE(bus.open(0, "127.0.0.1", free_port, {}, nullptr).is_ok());
  EXPECT_FALSE(bus.peer_unreachable());
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  bool refused = false;
  while (!refused && std::chrono::steady_clock::now() < until) {
    const rt::Status sent = bus.send(frame_of(0x1, 1), kFarDeadlineNs);
    CanRxFrame in;
    const rt::Status received = bus.receive(in);
    refused = bus.peer_unreachable();
    if (refused) {
      EXPECT_TRUE(sent.code() == StatusCode::kIoError || received.code() == StatusCode::kIoError);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(refused);
  EXPECT_GE(bus.stats().tx_errors + bus.stats().rx_errors, 1u);
}

TEST(UdpCanBus, PassedDeadlineDrops) {
  UdpPair p;
  EXPECT_EQ(p.a.send(frame_of(0x1, 1), rt::monotonic_now_ns() - 1).code(), StatusCode::kCapacity);
  EXPECT_EQ(p.a.stats().tx_dropped, 1u);
  EXPECT_EQ(p.a.stats().tx_frames, 0u);
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  CanRxFrame in;
  EXPECT_EQ(p.b.receive(in).code(), StatusCode::kUnavailable);
}

TEST(UdpCanBus, OpenRejectsBadPeersAndNamesThem) {
  UdpCanBus bus;
  std::string error;
  EXPECT_FALSE(bus.open(0, "", 20000, {}, &error).is_ok());
  EXPECT_FALSE(bus.open(0, "127.0.0.1", 0, {}, &error).is_ok());
  EXPECT_FALSE(bus.open(0, "not a host name", 20000, {}, &error).is_ok());
  EXPECT_NE(error.find("not a host name"), std::string::npos) << error;
  RawPeer taken;
  EXPECT_FALSE(bus.open(taken.port, "127.0.0.1", 20000, {}, &error).is_ok());
  EXPECT_NE(error.find(std::to_string(taken.port)), std::string::npos) << error;
  EXPECT_FALSE(bus.is_open());
}

}  // namespace
}  // namespace ahead::hal
