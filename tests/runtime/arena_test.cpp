#include "runtime/arena.h"

#include <gtest/gtest.h>

#include <random>

namespace dytanvo::rt {
namespace {

bool overlap_in_memory(uint64_t a, uint64_t asize, uint64_t b, uint64_t bsize) { return a < b + bsize && b < a + asize; }

TEST(ArenaPlanner, DisjointLifetimesShareMemory) {
  ArenaPlan plan = plan_arena({{1000, 0, 1}, {1000, 2, 3}}, 64);
  EXPECT_EQ(plan.offsets[0], plan.offsets[1]);
  EXPECT_EQ(plan.total, 1024u);
}

TEST(ArenaPlanner, OverlappingLifetimesDoNot) {
  ArenaPlan plan = plan_arena({{1000, 0, 2}, {500, 2, 3}}, 64);
  EXPECT_FALSE(overlap_in_memory(plan.offsets[0], 1000, plan.offsets[1], 500));
  EXPECT_EQ(plan.total, 1024u + 512u);
}

TEST(ArenaPlanner, OffsetsAreAligned) {
  ArenaPlan plan = plan_arena({{3, 0, 5}, {5, 0, 5}, {7, 0, 5}}, 64);
  for (uint64_t o : plan.offsets) EXPECT_EQ(o % 64, 0u);
}

TEST(ArenaPlanner, FillsGapsBetweenLiveTensors) {
  // A (0..9) and C (0..9) are live throughout; B (0..1) dies, D (5..6) can reuse B's bytes.
  ArenaPlan plan = plan_arena({{4096, 0, 9}, {2048, 0, 1}, {4096, 0, 9}, {2048, 5, 6}}, 64);
  EXPECT_EQ(plan.offsets[1], plan.offsets[3]);
  EXPECT_EQ(plan.total, 4096u * 2 + 2048u);
}

TEST(ArenaPlanner, RandomPlansNeverOverlapLiveTensors) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<ArenaRequest> reqs(1 + rng() % 40);
    uint64_t sum = 0;
    for (auto& r : reqs) {
      r.bytes = 1 + rng() % 5000;
      r.first = rng() % 30;
      r.last = r.first + rng() % 10;
      sum += (r.bytes + 15) / 16 * 16;
    }
    ArenaPlan plan = plan_arena(reqs, 16);
    EXPECT_LE(plan.total, sum);
    for (size_t i = 0; i < reqs.size(); ++i) {
      EXPECT_LE(plan.offsets[i] + reqs[i].bytes, plan.total);
      for (size_t j = i + 1; j < reqs.size(); ++j) {
        const bool live_together = reqs[i].first <= reqs[j].last && reqs[j].first <= reqs[i].last;
        if (live_together) {
          ASSERT_FALSE(overlap_in_memory(plan.offsets[i], reqs[i].bytes, plan.offsets[j], reqs[j].bytes))
              << "trial " << trial << " tensors " << i << " and " << j;
        }
      }
    }
  }
}

TEST(ArenaPlanner, EmptyPlan) {
  ArenaPlan plan = plan_arena({}, 64);
  EXPECT_EQ(plan.total, 0u);
}


// Blocks: the arena split into buffers of one binding range, no tensor straddling two.
TEST(ArenaPlanner, BlocksKeepEveryTensorInsideOne) {
  const ArenaPlan plan = plan_arena({{600, 0, 1}, {600, 0, 1}, {300, 0, 1}}, 64, 1024);
  EXPECT_EQ(plan.offsets[0], 0u);
  EXPECT_EQ(plan.offsets[1], 1024u);  // 640 would straddle the first block's end
  EXPECT_EQ(plan.offsets[2], 640u);   // the first block's gap still serves a smaller one
}

TEST(ArenaPlanner, PlansWithinOneBlockAreUnchanged) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    std::vector<ArenaRequest> reqs(1 + rng() % 30);
    for (auto& r : reqs) r = {1 + rng() % 3000, uint32_t(rng() % 20), 0};
    for (auto& r : reqs) r.last = r.first + rng() % 8;
    const ArenaPlan open = plan_arena(reqs, 16);
    const ArenaPlan blocked = plan_arena(reqs, 16, (open.total + 15) / 16 * 16);
    EXPECT_EQ(blocked.offsets, open.offsets) << "trial " << trial;
  }
}

TEST(ArenaPlanner, RandomBlockedPlansNeverStraddleABlock) {
  std::mt19937 rng(5);
  constexpr uint64_t kBlock = 8192;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<ArenaRequest> reqs(1 + rng() % 40);
    for (auto& r : reqs) r = {1 + rng() % kBlock, uint32_t(rng() % 30), 0};
    for (auto& r : reqs) r.last = r.first + rng() % 10;
    const ArenaPlan plan = plan_arena(reqs, 16, kBlock);
    for (size_t i = 0; i < reqs.size(); ++i) {
      EXPECT_EQ(plan.offsets[i] / kBlock, (plan.offsets[i] + reqs[i].bytes - 1) / kBlock) << "trial " << trial;
      for (size_t j = i + 1; j < reqs.size(); ++j) {
        if (reqs[i].first <= reqs[j].last && reqs[j].first <= reqs[i].last) {
          ASSERT_FALSE(overlap_in_memory(plan.offsets[i], reqs[i].bytes, plan.offsets[j], reqs[j].bytes));
        }
      }
    }
  }
}

}  // namespace
}  // namespace dytanvo::rt
