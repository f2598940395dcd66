// Two-thread stress tests of the handoff primitives; run again under ThreadSanitizer
// by tools/test (label tsan). Records are self-checking: every field derives from one
// sequence number, so a torn read shows as inconsistent fields.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "rt/spsc_ring.hpp"
#include "rt/triple_buffer.hpp"
#include "rt/versioned_slot.hpp"
#include "rt/worker_channel.hpp"

namespace ahead::rt {
namespace {

#ifdef AHEAD_SANITIZED
constexpr uint64_t kItems = 200'000;  // sanitizers are ~10x slower
#else
constexpr uint64_t kItems = 2'000'000;
#endif

struct Checked {
  uint64_t seq;
  uint64_t copies[7];
  static Checked make(uint64_t seq) {
    Checked c{seq, {}};
    for (uint64_t i = 0; i < 7; ++i) c.copies[i] = seq * 31 + i;
    return c;
  }
  bool consistent() const {
    for (uint64_t i = 0; i < 7; ++i) {
      if (copies[i] != seq * 31 + i) return false;
    }
    return true;
  }
};

TEST(HandoffStress, SpscRingDeliversEverythingInOrder) {
  SpscRing<Checked, 1024> ring;
  std::thread producer([&] {
    for (uint64_t i = 1; i <= kItems; ++i) {
      while (!ring.try_push(Checked::make(i))) std::this_thread::yield();
    }
  });
  uint64_t expected = 1, torn = 0, out_of_order = 0;
  Checked item{};
  while (expected <= kItems) {
    if (!ring.try_pop(item)) continue;
    if (!item.consistent()) ++torn;
    if (item.seq != expected) ++out_of_order;
    expected = item.seq + 1;
  }
  producer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(ring.size(), 0u);
}

TEST(HandoffStress, TripleBufferReaderSeesWholeMonotonicValues) {
  TripleBuffer<Checked> tb;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (uint64_t i = 1; i <= kItems; ++i) {
      Checked& slot = tb.write_buffer();
      slot = Checked::make(i);
      tb.publish();
    }
    done.store(true, std::memory_order_release);
  });
  uint64_t last = 0, torn = 0, backwards = 0, fresh = 0;
  Checked out{};
  while (!done.load(std::memory_order_acquire) || last < kItems) {
    if (!tb.read(out)) continue;
    ++fresh;
    if (!out.consistent()) ++torn;
    if (out.seq <= last) ++backwards;
    last = out.seq;
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, kItems);
  EXPECT_GT(fresh, 0u);
}

TEST(HandoffStress, VersionedSlotsNeverTornUnderConcurrentWriters) {
  constexpr size_t kSlots = 5;
  SlotPool<Checked, kSlots> pool;
  std::atomic<bool> stop{false};
  std::vector<std::thread> writers;
  for (uint64_t w = 0; w < 3; ++w) {
    writers.emplace_back([&, w] {
      for (uint64_t i = 1; i <= kItems / 4; ++i) pool.write(i % kSlots, Checked::make(w * 1'000'000'000 + i));
    });
  }
  std::thread stopper([&] {
    for (auto& t : writers) t.join();
    stop.store(true, std::memory_order_release);
  });
  uint64_t ok = 0, busy = 0, torn = 0;
  uint64_t last_version[kSlots] = {};
  uint64_t version_regressions = 0;
  Checked out{};
  while (!stop.load(std::memory_order_acquire)) {
    for (size_t s = 0; s < kSlots; ++s) {
      uint64_t version = 0;
      switch (pool.try_read(s, out, &version)) {
        case SlotRead::kOk:
          ++ok;
          if (!out.consistent()) ++torn;
          if (version < last_version[s]) ++version_regressions;
          last_version[s] = version;
          break;
        case SlotRead::kBusy: ++busy; break;
        case SlotRead::kEmpty: break;
      }
    }
  }
  stopper.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(version_regressions, 0u);
  EXPECT_GT(ok, 0u);
  uint64_t total_versions = 0;
  for (size_t s = 0; s < kSlots; ++s) total_versions += pool.version(s);
  EXPECT_EQ(total_versions, 3 * (kItems / 4));  // every write landed exactly once
  RecordProperty("busy_reads", static_cast<int>(busy));
}

}  // namespace
}  // namespace ahead::rt

namespace ahead::rt {
namespace {

struct Job {
  uint64_t value;
};

// An echo worker: result = request + 1, on its own thread.
void echo_worker(WorkerChannel<Job, Job>& channel, const std::atomic<bool>& stop) {
  while (const Job* job = channel.wait_for_request(stop)) {
    channel.result_buffer().value = job->value + 1;
    channel.publish();
  }
}

TEST(HandoffStress, WorkerChannelLockstepSeesEveryResultExactlyAtItsTime) {
  WorkerChannel<Job, Job> channel;
  channel.configure(TimingMode::kLockstep, 30);
  std::atomic<bool> stop{false};
  std::thread worker([&] { echo_worker(channel, stop); });
  uint64_t results = 0, wrong = 0, early = 0;
  Job out{};
  for (int64_t now = 0; now < 200'000; now += 10) {
    if (!channel.busy()) {
      channel.request_buffer().value = static_cast<uint64_t>(now);
      channel.submit(now);
    }
    if (channel.poll(now, out)) {
      ++results;
      if (out.value != static_cast<uint64_t>(channel.submitted_ns()) + 1) ++wrong;
      if (now != channel.submitted_ns() + 30) ++early;
    }
  }
  stop.store(true);
  channel.wake();
  worker.join();
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(early, 0u);  // lockstep: visible at submit + 30, never before, never after
  EXPECT_EQ(results, 200'000u / 40);
}

TEST(HandoffStress, WorkerChannelRealTimeNeverBlocksTheLoop) {
  WorkerChannel<Job, Job> channel;
  channel.configure(TimingMode::kRealTime, 0, 20'000);
  std::atomic<bool> stop{false};
  std::thread worker([&] { echo_worker(channel, stop); });
  uint64_t results = 0, wrong = 0, submitted = 0;
  Job out{};
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  uint64_t next = 1;
  while (std::chrono::steady_clock::now() < end) {
    if (!channel.busy()) {
      channel.request_buffer().value = next++;
      if (channel.submit(0)) ++submitted;
    }
    if (channel.poll(0, out)) {
      ++results;
      if (out.value != next) ++wrong;  // the answer to the last request
    }
  }
  stop.store(true);
  channel.wake();
  worker.join();
  EXPECT_EQ(wrong, 0u);
  EXPECT_GT(results, 10u);
  EXPECT_GE(submitted, results);
}

TEST(HandoffStress, WorkerChannelStopsPromptlyWhateverTheWorkerIsDoing) {
  // Each worker must be out of its loop within the deadline after stop + wake: a lost
  // wake-up fails the test here (the worker would otherwise sleep until ctest's timeout).
  constexpr auto kDeadline = std::chrono::seconds(2);
  for (int round = 0; round < 200; ++round) {
    WorkerChannel<Job, Job> channel;
    channel.configure(round % 2 ? TimingMode::kLockstep : TimingMode::kRealTime, 0, 10'000);
    std::atomic<bool> stop{false}, finished{false};
    std::thread worker([&] {
      echo_worker(channel, stop);
      finished.store(true, std::memory_order_release);
    });
    if (round % 3 == 0) {
      channel.submit(0);
    }
    const auto stopped_at = std::chrono::steady_clock::now();
    stop.store(true);
    channel.wake();
    while (!finished.load(std::memory_order_acquire) && std::chrono::steady_clock::now() - stopped_at < kDeadline) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    if (!finished.load(std::memory_order_acquire)) {
      ADD_FAILURE() << "round " << round << ": the worker did not stop within 2 s of stop + wake (a lost wake-up)";
      channel.wake();  // one more try, so the join below can end and the failure is reported
    }
    worker.join();
  }
}

}  // namespace
}  // namespace ahead::rt

namespace ahead::rt {
namespace {

// A worker that dies on its n-th request: it closes the channel with a failure result.
void dying_worker(WorkerChannel<Job, Job>& channel, const std::atomic<bool>& stop, uint64_t die_on) {
  uint64_t served = 0;
  while (const Job* job = channel.wait_for_request(stop)) {
    if (++served == die_on) {
      const Job failed{0};
      channel.close(&failed);
      return;
    }
    channel.result_buffer().value = job->value + 1;
    channel.publish();
  }
}

TEST(HandoffStress, AWorkerThatDiesNeverBlocksTheLoopAndIsSeenDeadAtItsModelledTime) {
  for (const TimingMode mode : {TimingMode::kLockstep, TimingMode::kRealTime}) {
    for (int round = 0; round < 50; ++round) {
      WorkerChannel<Job, Job> channel;
      channel.configure(mode, 30, 10'000);
      std::atomic<bool> stop{false};
      const uint64_t die_on = 1 + static_cast<uint64_t>(round % 5);
      std::thread worker([&] { dying_worker(channel, stop, die_on); });
      uint64_t answers = 0, failures = 0;
      int64_t seen_dead_at = -1, last_submit = -1;
      Job out{};
      const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
      for (int64_t now = 0; std::chrono::steady_clock::now() < end && now < 100'000; now += 10) {
        if (!channel.busy()) {
          channel.request_buffer().value = static_cast<uint64_t>(now) + 7;
          if (channel.submit(now)) last_submit = now;
        }
        if (channel.poll(now, out)) (out.value == 0 ? failures : answers) += 1;
        if (!channel.worker_alive() && seen_dead_at < 0) seen_dead_at = now;
        if (mode == TimingMode::kRealTime) std::this_thread::sleep_for(std::chrono::microseconds(50));
      }
      stop.store(true);
      channel.wake();
      worker.join();  // it returned by itself
      EXPECT_EQ(answers, die_on - 1);
      EXPECT_EQ(failures, 1u);      // the request it died on got the failure
      EXPECT_TRUE(channel.busy());  // closed: nothing more is accepted
      EXPECT_FALSE(channel.submit(0));
      ASSERT_GE(seen_dead_at, 0);
      // Lockstep: dead from exactly the tick its failed answer was due.
      if (mode == TimingMode::kLockstep) {
        EXPECT_EQ(seen_dead_at, last_submit + 30);
      }
    }
  }
}

TEST(HandoffStress, AHungChannelNeverAnswers) {
  WorkerChannel<Job, Job> channel;
  channel.configure(TimingMode::kLockstep, 30);
  std::atomic<bool> stop{false};
  std::thread worker([&] { echo_worker(channel, stop); });
  Job out{};
  channel.submit(0);
  ASSERT_TRUE(channel.poll(30, out));
  channel.submit(40);
  channel.hang();
  for (int64_t now = 40; now < 10'000; now += 10) EXPECT_FALSE(channel.poll(now, out));
  EXPECT_TRUE(channel.busy());
  stop.store(true);
  channel.wake();
  worker.join();
}

}  // namespace
}  // namespace ahead::rt
