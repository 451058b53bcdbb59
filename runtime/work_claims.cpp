#include "runtime/work_claims.h"

#include <algorithm>

#include "runtime/context.h"

namespace dytanvo::rt {

// Claimed workgroups pay where a CPU driver runs a dispatch's workgroups on several threads:
// lavapipe gives each thread a fixed, contiguous share, so a dispatch lasts as long as the
// slowest share, and a core shared with another process (a spinning loop pinned to one of the 2
// cores) made a Winograd GEMM 1.74x slower with 2 threads, barely faster than 1 thread alone.
// Needs subgroup ballot (the claim is made by one lane and broadcast) and workgroups of one
// subgroup, or with claim_subgroups a whole number of them in x; a thread's share of the units
// must fit the claim counters' 16 bits.
// lavapipe (gallivm) ends all of an invocation's loops once it has run 65535 iterations in all,
// so each persistent workgroup claims at most what fits in 60000 (measured: a persistent
// workgroup per thread left whole rows of a 112x160 map unwritten); each thread gets enough of
// them to do the whole grid alone.
// Tuning::claimed_work off (DYTANVO_CLAIMED_WORK=0) keeps the plain grid.
ClaimPlan plan_claims(const DeviceInfo& info, const Tuning& tuning, const Dispatch& d) {
  if (!d.claimable || !info.is_cpu() || !info.subgroup_ballot || !tuning.claimed_work) return {};
  const uint32_t threads = tuning.driver_threads;
  const uint64_t invocations = uint64_t(d.local_size[0]) * d.local_size[1] * d.local_size[2];
  const uint32_t subgroup = std::max(info.subgroup_size, 1u);
  // Claimers per workgroup: its subgroups, or the workgroup itself.
  const uint64_t per_workgroup = d.claim_subgroups ? d.local_size[0] / subgroup : 1;
  const bool fits = d.claim_subgroups
                        ? d.local_size[0] % subgroup == 0 && d.local_size[1] == 1 && d.local_size[2] == 1
                        : invocations <= subgroup;
  const uint64_t units = uint64_t(d.groups[0]) * d.groups[1] * d.groups[2] * per_workgroup;
  // Of gallivm's 65535, shared by a workgroup's subgroups (in case it runs them in one function).
  const uint64_t loop_budget = 60000 / per_workgroup;
  if (threads < 2 || !fits || units / threads + threads >= 0xffff || d.loop_iterations + 1 + threads > loop_budget)
    return {};
  // Each claimed unit costs its loops plus one pass of the claiming loop; failed claims one pass each.
  const uint64_t claims = std::min<uint64_t>((loop_budget - threads) / (uint64_t(d.loop_iterations) + 1), units);
  // Claimers per thread, enough for all the units, in whole workgroups.
  const uint64_t per_thread = ((units + claims - 1) / claims + per_workgroup - 1) / per_workgroup * per_workgroup;
  const uint64_t workgroups = per_thread / per_workgroup * threads;
  // A range's 16-bit counts also take each claimer's one failed claim.
  if (workgroups > 0xffff || units / threads + 1 + workgroups * per_workgroup >= 0xffff) return {};
  return {threads, uint32_t(workgroups), uint32_t(claims)};
}

}  // namespace dytanvo::rt
