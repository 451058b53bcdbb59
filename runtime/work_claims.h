// Work claimed at run time (shaders/claimed_work.glsl): on CPU drivers a claimable dispatch runs
// as a few persistent workgroups per driver thread that claim the grid's workgroups (or
// subgroups' shares of them) through atomic counters, instead of lavapipe's fixed shares, so a
// thread slowed by other work on its core is helped by the others.
#pragma once

#include <cstdint>

#include "runtime/dispatch.h"

namespace dytanvo::rt {

struct DeviceInfo;
struct Tuning;

struct ClaimPlan {
  uint32_t threads = 0;        // the ranges of the grid, one per driver thread (0: the plain grid)
  uint32_t workgroups = 0;     // persistent workgroups dispatched, a whole number per thread
  uint32_t claims = 0;         // units (workgroups or subgroups' shares) each claimer may claim
  uint32_t first_counter = 0;  // its counters' first word in the program's counters (one per thread)
};

// How `d` is claimed on `info` with `tuning`; threads 0 where it runs the plain grid.
ClaimPlan plan_claims(const DeviceInfo& info, const Tuning& tuning, const Dispatch& d);

}  // namespace dytanvo::rt
