#include "runtime/hazard.h"

#include <gtest/gtest.h>

namespace dytanvo::rt {
namespace {

const int A = 0, B = 0;
const ByteRange a0{&A, 0, 100}, a1{&A, 100, 200}, a_mid{&A, 50, 150}, b0{&B, 0, 100};
using R = std::vector<ByteRange>;

TEST(HazardTracker, ReadAfterWriteNeedsBarrier) {
  HazardTracker h;
  EXPECT_FALSE(h.next(R{}, R{a0}));
  EXPECT_TRUE(h.next(R{a0}, R{a1}));
}

TEST(HazardTracker, IndependentWritesShareNoBarrier) {
  HazardTracker h;
  EXPECT_FALSE(h.next(R{b0}, R{a0}));
  EXPECT_FALSE(h.next(R{b0}, R{a1}));  // disjoint ranges of one buffer, both only reading b0
}

TEST(HazardTracker, WriteAfterWriteAndWriteAfterRead) {
  HazardTracker h;
  h.next(R{}, R{a0});
  EXPECT_TRUE(h.next(R{}, R{a_mid}));  // WAW on the overlap
  HazardTracker war;
  war.next(R{a0}, R{b0});
  EXPECT_TRUE(war.next(R{}, R{a_mid}));  // WAR: overwriting what the previous dispatch reads
}

TEST(HazardTracker, BarrierClearsPendingAccesses) {
  HazardTracker h;
  h.next(R{}, R{a0});
  EXPECT_TRUE(h.next(R{a0}, R{b0}));
  // After that barrier only b0 (written) and a0 (read) are pending.
  EXPECT_FALSE(h.next(R{a0}, R{a1}));
  EXPECT_TRUE(h.next(R{b0}, R{}));
}

TEST(HazardTracker, AdjacentRangesDoNotConflict) {
  HazardTracker h;
  h.next(R{}, R{a0});
  EXPECT_FALSE(h.next(R{a1}, R{}));
}

}  // namespace
}  // namespace dytanvo::rt
