// Fixed-capacity containers and the arena.
#include <gtest/gtest.h>

#include <cstdint>
#include <type_traits>

#include "rt/arena.hpp"
#include "rt/fixed_string.hpp"
#include "rt/fixed_vector.hpp"

namespace ahead::rt {
namespace {

TEST(FixedVector, RefusesToGrowPastCapacity) {
  FixedVector<int, 3> v;
  EXPECT_TRUE(v.empty());
  EXPECT_TRUE(v.push_back(1));
  EXPECT_TRUE(v.push_back(2));
  EXPECT_TRUE(v.push_back(3));
  EXPECT_TRUE(v.full());
  EXPECT_FALSE(v.push_back(4));
  EXPECT_EQ(v.size(), 3u);
  EXPECT_EQ(v.back(), 3);
  v.erase_at(0);
  EXPECT_EQ(v[0], 2);
  EXPECT_EQ(v[1], 3);
  EXPECT_EQ(v.size(), 2u);
  int sum = 0;
  for (int x : v) sum += x;
  EXPECT_EQ(sum, 5);
  EXPECT_FALSE(v.resize(4));
  EXPECT_TRUE(v.resize(3));
  EXPECT_EQ(v[2], 0);
  v.clear();
  EXPECT_TRUE(v.empty());
  static_assert(std::is_trivially_copyable_v<FixedVector<int, 3>>);
}

TEST(FixedString, TruncatesAndReportsIt) {
  FixedString<8> s;
  EXPECT_TRUE(s.assign("abc"));
  EXPECT_EQ(s, "abc");
  EXPECT_TRUE(s.append("defgh"));
  EXPECT_EQ(s.size(), 8u);
  EXPECT_FALSE(s.append("x"));
  EXPECT_EQ(s, "abcdefgh");
  EXPECT_FALSE(s.assign("0123456789"));
  EXPECT_EQ(s, "01234567");
  EXPECT_EQ(s.c_str()[8], '\0');
  static_assert(std::is_trivially_copyable_v<FixedString<8>>);
}

TEST(FixedString, TruncatesAtACharacterBoundaryNotInsideAUtf8Sequence) {
  FixedString<4> s;
  EXPECT_FALSE(s.assign("ab\xc3\xa9z"));  // "abéz": the 2-byte é would end at byte 4, z past it
  EXPECT_EQ(s.view(), "ab\xc3\xa9");
  EXPECT_FALSE(s.assign("abc\xc3\xa9"));  // é would be split: dropped whole
  EXPECT_EQ(s.view(), "abc");
  EXPECT_FALSE(s.assign("\xe2\x82\xac\xe2\x82\xac"));  // two 3-byte euro signs: one fits
  EXPECT_EQ(s.view(), "\xe2\x82\xac");
  EXPECT_EQ(utf8_prefix("abcdef", 3), "abc");
  EXPECT_EQ(utf8_prefix("ab", 3), "ab");
}

TEST(FixedString, AppendfFormatsAndTruncates) {
  FixedString<16> s("k=");
  EXPECT_TRUE(s.appendf("%d,%.1f", 42, 2.25));
  EXPECT_EQ(s, "k=42,2.2");
  EXPECT_FALSE(s.appendf(" %s", "too long for the rest"));
  EXPECT_EQ(s.size(), 16u);
  EXPECT_EQ(s, "k=42,2.2 too lon");
}

TEST(Arena, AlignsHandsOutAndRunsOut) {
  Arena arena(256);
  auto bytes = arena.allocate<uint8_t>(3);
  ASSERT_EQ(bytes.size(), 3u);
  auto doubles = arena.allocate<double>(4);
  ASSERT_EQ(doubles.size(), 4u);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(doubles.data()) % alignof(double), 0u);
  EXPECT_EQ(doubles[3], 0.0);
  struct Pose {
    double x, y;
  };
  Pose* p = arena.create<Pose>(Pose{1.0, 2.0});
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->y, 2.0);
  EXPECT_TRUE(arena.allocate<double>(100).empty());
  EXPECT_EQ(arena.failed_allocations(), 1u);
  const size_t used = arena.used();
  arena.reset();
  EXPECT_EQ(arena.used(), 0u);
  EXPECT_EQ(arena.high_water(), used);
  EXPECT_EQ(arena.allocate<double>(32).size(), 32u);
}

}  // namespace
}  // namespace ahead::rt
