// Handoff primitives, single-threaded semantics.
#include <gtest/gtest.h>

#include "rt/double_buffer.hpp"
#include "rt/spsc_ring.hpp"
#include "rt/triple_buffer.hpp"
#include "rt/versioned_slot.hpp"

namespace ahead::rt {
namespace {

TEST(SpscRing, FifoOrderFullAndWrapAround) {
  SpscRing<int, 4> ring;
  int out = 0;
  EXPECT_FALSE(ring.try_pop(out));
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(round * 10 + i));
    EXPECT_FALSE(ring.try_push(99));
    EXPECT_EQ(ring.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(ring.try_pop(out));
      EXPECT_EQ(out, round * 10 + i);
    }
    EXPECT_FALSE(ring.try_pop(out));
  }
  EXPECT_EQ(ring.dropped(), 3u);
}

TEST(TripleBuffer, ReaderGetsTheNewestValueOnce) {
  TripleBuffer<int> tb;
  int out = -1;
  EXPECT_FALSE(tb.update());
  EXPECT_FALSE(tb.has_value());
  tb.write(1);
  tb.write(2);
  tb.write(3);
  EXPECT_TRUE(tb.read(out));
  EXPECT_EQ(out, 3);
  EXPECT_TRUE(tb.has_value());
  EXPECT_FALSE(tb.read(out));  // nothing new: the same value, not fresh
  EXPECT_EQ(out, 3);
  tb.write_buffer() = 4;  // in-place fill is not visible before publish()
  EXPECT_FALSE(tb.update());
  tb.publish();
  EXPECT_TRUE(tb.update());
  EXPECT_EQ(tb.read_buffer(), 4);
  EXPECT_EQ(tb.publish_count(), 4u);
}

TEST(DoubleBuffer, ReadersSeeTheNewestUntilTheNextPublishWithoutACopy) {
  DoubleBuffer<int> b;
  const DoubleBuffer<int>& reader = b;
  EXPECT_EQ(reader.newest(), 0);
  b.back() = 1;  // filled in place: not visible before publish()
  EXPECT_EQ(reader.newest(), 0);
  const int* filled = &b.back();
  b.publish();
  EXPECT_EQ(reader.newest(), 1);
  EXPECT_EQ(&reader.newest(), filled);  // the same object: swapped, not copied
  b.back() = 2;
  EXPECT_EQ(reader.newest(), 1);
  b.publish();
  EXPECT_EQ(reader.newest(), 2);
  b.reset();
  EXPECT_EQ(reader.newest(), 0);
  EXPECT_EQ(b.back(), 0);
}

struct Record {
  uint64_t id;
  double values[5];
  char tag[3];
};

TEST(VersionedSlot, EmptyThenVersionedRecords) {
  VersionedSlot<Record> slot;
  Record out{};
  EXPECT_EQ(slot.try_read(out), SlotRead::kEmpty);
  EXPECT_EQ(slot.version(), 0u);
  EXPECT_EQ(slot.write(Record{7, {1, 2, 3, 4, 5}, "ab"}), 1u);
  uint64_t version = 0;
  ASSERT_EQ(slot.try_read(out, &version), SlotRead::kOk);
  EXPECT_EQ(version, 1u);
  EXPECT_EQ(out.id, 7u);
  EXPECT_EQ(out.values[4], 5.0);
  EXPECT_STREQ(out.tag, "ab");
  EXPECT_EQ(slot.write(Record{8, {}, "cd"}), 2u);
  ASSERT_EQ(slot.try_read(out, &version), SlotRead::kOk);
  EXPECT_EQ(version, 2u);
  EXPECT_EQ(out.id, 8u);
}

TEST(SlotPool, SlotsAreIndependent) {
  SlotPool<Record, 5> pool;
  pool.write(3, Record{33, {}, "x"});
  Record out{};
  EXPECT_EQ(pool.try_read(0, out), SlotRead::kEmpty);
  ASSERT_EQ(pool.try_read(3, out), SlotRead::kOk);
  EXPECT_EQ(out.id, 33u);
  EXPECT_EQ(pool.version(3), 1u);
  EXPECT_EQ(pool.version(4), 0u);
}

}  // namespace
}  // namespace ahead::rt
