// The script pool and the Brain's decision word (planning/decision.hpp) under
// concurrent writers, as the Cerebellum and Brain workers use them, with the loop's
// selector reading continuously. Run again under ThreadSanitizer by tools/test (label
// tsan). Records are self-checking: every field derives from the record's context id,
// so a torn read shows as inconsistent fields.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "planning/decision.hpp"

namespace ahead::planning {
namespace {

#ifdef AHEAD_SANITIZED
constexpr uint64_t kWritesPerWriter = 2'000;  // sanitizers are ~10x slower
#else
constexpr uint64_t kWritesPerWriter = 5'000;
#endif
constexpr size_t kWriters = 3;
constexpr auto kTimeLimit = std::chrono::milliseconds(500);  // per test at most, whatever the build

static_assert(std::is_trivially_copyable_v<ScriptRecord>);

// Context ids: writer number in bits 40+, sequence below (fits the decision word's 48 bits).
uint64_t context_id(size_t writer, uint64_t seq) { return (static_cast<uint64_t>(writer) + 1) << 40 | seq; }
size_t writer_of(uint64_t id) { return static_cast<size_t>(id >> 40) - 1; }
uint64_t seq_of(uint64_t id) { return id & ((uint64_t{1} << 40) - 1); }

ScriptRecord make_record(uint64_t id, size_t slot) {
  ScriptRecord r;
  r.context_id = id;
  r.path_index = static_cast<uint8_t>(slot);
  const size_t n = 1 + id % kMaxScriptPrimitives;
  for (size_t j = 0; j < n; ++j) {
    r.script.push_back({static_cast<Action>((id + j) % 5), static_cast<float>((id * 7 + j) % 1000)});
  }
  r.path.id = static_cast<uint8_t>(id);
  r.path.waypoint = {static_cast<double>(id), -static_cast<double>(id)};
  r.path.length_m = static_cast<double>(id % 977);
  for (size_t l = 0; l < kKeypoints; ++l) {
    r.path.keypoints[l].position = {static_cast<double>(id + l), static_cast<double>(2 * id + l)};
    r.path.keypoints[l].s_m = static_cast<double>(l);
  }
  r.path.direction.assign("ctx " + std::to_string(id));
  return r;
}

bool consistent(const ScriptRecord& r, size_t slot) {
  const uint64_t id = r.context_id;
  if (r.path_index != slot || r.script.size() != 1 + id % kMaxScriptPrimitives) return false;
  for (size_t j = 0; j < r.script.size(); ++j) {
    if (r.script[j].action != static_cast<Action>((id + j) % 5)) return false;
    if (r.script[j].value != static_cast<float>((id * 7 + j) % 1000)) return false;
  }
  if (r.path.id != static_cast<uint8_t>(id) || r.path.waypoint.x_m != static_cast<double>(id) ||
      r.path.waypoint.y_m != -static_cast<double>(id) || r.path.length_m != static_cast<double>(id % 977)) {
    return false;
  }
  for (size_t l = 0; l < kKeypoints; ++l) {
    if (r.path.keypoints[l].position.x_m != static_cast<double>(id + l)) return false;
    if (r.path.keypoints[l].position.y_m != static_cast<double>(2 * id + l)) return false;
  }
  return r.path.direction.view() == "ctx " + std::to_string(id);
}

TEST(ScriptPoolStress, ConcurrentWritersNeverShowTheReaderATornScript) {
  ScriptPool pool;
  std::atomic<bool> go{false}, reader_saw_enough{false};
  std::atomic<size_t> writers_done{0};
  std::array<std::array<uint64_t, ScriptPool::kSlots>, kWriters> written{};  // per writer, per slot
  const auto deadline = std::chrono::steady_clock::now() + kTimeLimit;
  std::vector<std::thread> writers;
  for (size_t w = 0; w < kWriters; ++w) {
    writers.emplace_back([&, w] {
      while (!go.load(std::memory_order_acquire)) std::this_thread::yield();
      std::array<uint64_t, ScriptPool::kSlots> mine{};  // local: no false sharing between writers
      // At least kWritesPerWriter writes, and on until the reader has seen progress
      // (on a loaded machine the threads may otherwise not overlap at all).
      for (uint64_t i = 1;; ++i) {
        // Every slot gets several writers (the seqlock serialises them).
        const size_t slot = (i + w) % ScriptPool::kSlots;
        pool.write(slot, make_record(context_id(w, i), slot));
        ++mine[slot];
        if (i >= kWritesPerWriter && reader_saw_enough.load(std::memory_order_acquire)) break;
        if (i % 64 == 0 && std::chrono::steady_clock::now() > deadline) break;
        if (i % 4 == 0) std::this_thread::yield();
      }
      written[w] = mine;
      writers_done.fetch_add(1, std::memory_order_release);
    });
  }
  go.store(true, std::memory_order_release);

  // The selector's side: one attempt per slot per "tick", continuously.
  uint64_t ok = 0, busy = 0, torn = 0, backwards = 0, version_backwards = 0;
  std::array<std::array<uint64_t, ScriptPool::kSlots>, kWriters> last_seq{};
  std::array<uint64_t, ScriptPool::kSlots> last_version{};
  std::vector<uint64_t> distinct;
  ScriptRecord record;
  auto read_all = [&] {
    for (size_t slot = 0; slot < ScriptPool::kSlots; ++slot) {
      uint64_t version = 0;
      const rt::SlotRead status = pool.try_read(slot, record, &version);
      if (status == rt::SlotRead::kBusy) ++busy;
      if (status != rt::SlotRead::kOk) continue;
      ++ok;
      if (!consistent(record, slot)) {
        ++torn;
        continue;
      }
      const size_t w = writer_of(record.context_id);
      if (w >= kWriters) {
        ++torn;
        continue;
      }
      if (seq_of(record.context_id) < last_seq[w][slot]) ++backwards;
      last_seq[w][slot] = seq_of(record.context_id);
      if (version < last_version[slot]) ++version_backwards;
      last_version[slot] = version;
      if (distinct.size() < 1000 && (distinct.empty() || distinct.back() != record.context_id)) {
        distinct.push_back(record.context_id);
        if (distinct.size() == 100) reader_saw_enough.store(true, std::memory_order_release);
      }
    }
  };
  while (writers_done.load(std::memory_order_acquire) < kWriters) read_all();
  for (auto& t : writers) t.join();
  read_all();

  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);  // one writer's scripts in a slot appear in their order
  EXPECT_EQ(version_backwards, 0u);
  EXPECT_GT(ok, 0u);
  EXPECT_GT(distinct.size(), 10u) << "the reader saw no progress (ok " << ok << ", busy " << busy << ")";
  // Every write counted, and the last one is what a quiet pool returns.
  for (size_t slot = 0; slot < ScriptPool::kSlots; ++slot) {
    uint64_t total = 0;
    for (size_t w = 0; w < kWriters; ++w) total += written[w][slot];
    EXPECT_EQ(pool.version(slot), total) << slot;
    uint64_t version = 0;
    ASSERT_EQ(pool.try_read(slot, record, &version), rt::SlotRead::kOk) << slot;
    EXPECT_TRUE(consistent(record, slot)) << slot;
    EXPECT_EQ(version, total) << slot;
  }
}

TEST(DecisionWordStress, TheDecisionIsNeverTornAndEachBrainsDecisionsOnlyMoveForward) {
  BrainDecisionWord word;
  auto make = [](uint64_t id) {
    return BrainDecision{id, static_cast<uint8_t>(id % 251),
                         (id & 1) != 0 ? BrainDecision::Kind::kPath : BrainDecision::Kind::kStop};
  };
  std::atomic<bool> go{false}, reader_saw_enough{false};
  std::atomic<size_t> writers_done{0};
  std::array<uint64_t, kWriters> published{};  // each writer's last sequence number
  const auto deadline = std::chrono::steady_clock::now() + kTimeLimit;
  std::vector<std::thread> writers;
  for (size_t w = 0; w < kWriters; ++w) {
    writers.emplace_back([&, w] {
      while (!go.load(std::memory_order_acquire)) std::this_thread::yield();
      uint64_t i = 1;
      for (;; ++i) {
        word.publish(make(context_id(w, i)));
        if (i >= 5 * kWritesPerWriter && reader_saw_enough.load(std::memory_order_acquire)) break;
        if (i % 256 == 0) {
          if (std::chrono::steady_clock::now() > deadline) break;
          std::this_thread::yield();
        }
      }
      published[w] = i;  // once, at the end (no false sharing in the loop)
      writers_done.fetch_add(1, std::memory_order_release);
    });
  }
  go.store(true, std::memory_order_release);
  uint64_t reads = 0, none = 0, torn = 0, backwards = 0, changes = 0;
  std::array<uint64_t, kWriters> last{};
  uint64_t previous = 0;
  auto check = [&] {
    const BrainDecision d = word.read();
    ++reads;
    if (d.kind == BrainDecision::Kind::kNone && d.context_id == 0) {
      ++none;
      return;
    }
    const size_t w = writer_of(d.context_id);
    const BrainDecision expected = make(d.context_id);
    if (w >= kWriters || d.choice != expected.choice || d.kind != expected.kind) {
      ++torn;
      return;
    }
    if (seq_of(d.context_id) < last[w]) ++backwards;
    last[w] = seq_of(d.context_id);
    changes += d.context_id != previous;
    previous = d.context_id;
    if (changes == 100) reader_saw_enough.store(true, std::memory_order_release);
  };
  while (writers_done.load(std::memory_order_acquire) < kWriters) check();
  for (auto& t : writers) t.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_GT(changes, 10u) << "reads " << reads << ", none " << none;
  // After the writers: the last decision of one of them, whole.
  const BrainDecision final_decision = word.read();
  ASSERT_LT(writer_of(final_decision.context_id), kWriters);
  EXPECT_EQ(seq_of(final_decision.context_id), published[writer_of(final_decision.context_id)]);
  EXPECT_EQ(final_decision.choice, make(final_decision.context_id).choice);
  word.clear();
  EXPECT_EQ(word.read().kind, BrainDecision::Kind::kNone);
  EXPECT_EQ(word.read().context_id, 0u);
}

TEST(DecisionWord, PacksTheFull48BitContextIdChoiceAndKind) {
  for (uint64_t id : {uint64_t{0}, uint64_t{1}, uint64_t{0x123456789a}, (uint64_t{1} << 48) - 1}) {
    for (uint8_t choice : {uint8_t{0}, uint8_t{4}, uint8_t{255}}) {
      for (auto kind : {BrainDecision::Kind::kNone, BrainDecision::Kind::kPath, BrainDecision::Kind::kStop}) {
        const BrainDecision d = BrainDecision::unpack(BrainDecision{id, choice, kind}.pack());
        EXPECT_EQ(d.context_id, id);
        EXPECT_EQ(d.choice, choice);
        EXPECT_EQ(d.kind, kind);
      }
    }
  }
  // Nothing published reads as "none, context 0".
  BrainDecisionWord word;
  EXPECT_EQ(word.read().kind, BrainDecision::Kind::kNone);
  EXPECT_EQ(word.read().context_id, 0u);
}

TEST(ScriptPool, TheInvariantDetectsARecordMixedFromTwoWrites) {
  const ScriptRecord a = make_record(context_id(0, 17), 1), b = make_record(context_id(1, 18), 1);
  ASSERT_TRUE(consistent(a, 1));
  ASSERT_TRUE(consistent(b, 1));
  EXPECT_FALSE(consistent(a, 2));  // wrong slot
  ScriptRecord mixed = a;
  mixed.script = b.script;  // the first half of one write, the rest of another
  EXPECT_FALSE(consistent(mixed, 1));
  mixed = a;
  mixed.path.keypoints[7] = b.path.keypoints[7];
  EXPECT_FALSE(consistent(mixed, 1));
  mixed = a;
  mixed.path.direction = b.path.direction;
  EXPECT_FALSE(consistent(mixed, 1));
  mixed = a;
  mixed.script[0].value += 1.0f;
  EXPECT_FALSE(consistent(mixed, 1));
}

TEST(ScriptPool, EmptySlotsReadEmptyAndWritesAreVersioned) {
  ScriptPool pool;
  ScriptRecord r;
  for (size_t slot = 0; slot < ScriptPool::kSlots; ++slot) EXPECT_EQ(pool.try_read(slot, r), rt::SlotRead::kEmpty);
  EXPECT_EQ(pool.write(2, make_record(context_id(0, 5), 2)), 1u);
  EXPECT_EQ(pool.write(2, make_record(context_id(0, 6), 2)), 2u);
  uint64_t version = 0;
  ASSERT_EQ(pool.try_read(2, r, &version), rt::SlotRead::kOk);
  EXPECT_EQ(version, 2u);
  EXPECT_EQ(r.context_id, context_id(0, 6));
  EXPECT_TRUE(consistent(r, 2));
  EXPECT_EQ(pool.try_read(1, r), rt::SlotRead::kEmpty);  // other slots untouched
}

}  // namespace
}  // namespace ahead::planning
