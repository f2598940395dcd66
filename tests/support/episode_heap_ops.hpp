// The loop thread's heap operations over one episode, as the allocation tests count them:
// set up, started, 20 ticks of warm-up (first-touch work), then every tick to the end.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include "firmware_like/sim_episode.hpp"
#include "tests/support/alloc_counter.hpp"

namespace ahead::test {

struct EpisodeHeapOps {
  HeapOps ops;
  int counted_ticks = 0;
  firmware::EpisodeOutcome outcome;
};

inline EpisodeHeapOps count_episode_heap_ops(const sim::Episode& episode, const firmware::EpisodeOptions& options) {
  EpisodeHeapOps out;
  firmware::SimEpisode run;
  std::string error;
  EXPECT_TRUE(run.setup(episode, options, &error)) << error;
  EXPECT_TRUE(run.start());
  for (int i = 0; i < 20; ++i) run.step();
  start_counting_heap_ops();
  while (run.step()) ++out.counted_ticks;
  out.ops = stop_counting_heap_ops();
  out.outcome = run.finish();
  return out;
}

}  // namespace ahead::test
