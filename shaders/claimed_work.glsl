// Work claimed at run time (Dispatch::claimable, runtime/program.cpp): on CPU drivers the program
// dispatches a few persistent workgroups per driver thread, which the driver runs one after
// another on that thread, and each claims the grid's units of work one at a time (at most
// p.claims of them: lavapipe stops an invocation's loops after 65535 iterations in all), so a
// thread slowed by other work on its core does fewer of them. A unit is one of the grid's
// workgroups (workgroups of one subgroup) or, with CLAIMED_SUBGROUPS, one subgroup's share of
// one (wider workgroups in x without barriers, each subgroup claiming alone).
// The units are cut into one contiguous range per thread. A thread's claimers first take its own
// range from the front; when that is done they take over the other ranges from their back, so
// every thread walks through consecutive units (those that share inputs run back to back).
// A range's counter holds the claims from its front in its low 16 bits and those from its back
// in its high 16 bits: a claim wins while the two together stay below the range's size.
//
// The including shader defines CLAIMED_CONSTANT_ID (the specialization constant after its
// own), CLAIMED_BINDING (the binding after its own) and, for subgroup units, CLAIMED_SUBGROUPS;
// ends its push-constant block `p` with the words the program appends,
// `uint grid_x, grid_y, grid_z, counter_base, claims;` (the grid in workgroups, the first of its
// counters, the claims per claimer); and has CLAIMED_MAIN(f) define main() around its function
// f(uvec3 workgroup), or with CLAIMED_SUBGROUPS f(uvec3 global_invocation_id).
// Needs GL_KHR_shader_subgroup_ballot enabled before any declaration (the claim is one lane's,
// broadcast to the others).

// 0: the plain grid (gl_WorkGroupID); else the threads whose claimers were dispatched.
layout(constant_id = CLAIMED_CONSTANT_ID) const uint CLAIM_THREADS = 0;
layout(std430, binding = CLAIMED_BINDING) coherent buffer ClaimCounters { uint claim_counters[]; };
#ifdef CLAIMED_SUBGROUPS
const bool CLAIM_SUBGROUPS = true;
#else
const bool CLAIM_SUBGROUPS = false;
#endif

uint claim_units() {
  const uint per_workgroup = CLAIM_SUBGROUPS ? gl_WorkGroupSize.x / gl_SubgroupSize : 1u;
  return p.grid_x * per_workgroup * p.grid_y * p.grid_z;
}

// The next unit of range `range`, or false once the range is used up.
bool claim(uint range, bool from_front, out uint unit) {
  const uint total = claim_units();
  const uint first = total / CLAIM_THREADS * range + min(range, total % CLAIM_THREADS);
  const uint end = first + total / CLAIM_THREADS + (range < total % CLAIM_THREADS ? 1u : 0u);
  uint before = 0u;
  if (subgroupElect()) before = atomicAdd(claim_counters[p.counter_base + range], from_front ? 1u : 0x10000u);
  before = subgroupBroadcastFirst(before);
  const uint fronts = before & 0xffffu, backs = before >> 16;
  unit = from_front ? first + fronts : end - 1u - backs;
  return fronts + backs < end - first;
}

// Workgroup unit: its place in the grid, x fastest.
uvec3 grid_position(uint unit) {
  return uvec3(unit % p.grid_x, (unit / p.grid_x) % p.grid_y, unit / (p.grid_x * p.grid_y));
}

// Subgroup unit: this lane's global invocation id (workgroups in x only; units run along x first,
// a subgroup's lanes consecutive).
uvec3 unit_invocation(uint unit) {
  const uint row = p.grid_x * (gl_WorkGroupSize.x / gl_SubgroupSize);
  return uvec3((unit % row) * gl_SubgroupSize + gl_SubgroupInvocationID, (unit / row) % p.grid_y, unit / row / p.grid_y);
}

// This claimer's place among the dispatched ones (a thread's are consecutive), and their number.
uint claimer_index() { return CLAIM_SUBGROUPS ? gl_WorkGroupID.x * gl_NumSubgroups + gl_SubgroupID : gl_WorkGroupID.x; }
uint claimers() { return CLAIM_SUBGROUPS ? gl_NumWorkGroups.x * gl_NumSubgroups : gl_NumWorkGroups.x; }

// main() around the shader's function f, which takes the workgroup id (CLAIMED_MAIN) or, with
// CLAIMED_SUBGROUPS, the global invocation id: the plain grid's, or the claimed units' in turn.
// A claimer takes its thread's range from the front, then each other range in turn from the
// back, until all are used up (a used-up range stays so) or it has claimed p.claims units.
#define CLAIMED_MAIN(f)                                                          \
  void main() {                                                                  \
    if (CLAIM_THREADS == 0u) {                                                   \
      f(CLAIM_SUBGROUPS ? gl_GlobalInvocationID : gl_WorkGroupID);               \
      return;                                                                    \
    }                                                                            \
    uint range = claimer_index() * CLAIM_THREADS / claimers();                   \
    uint unit, claimed = 0u;                                                     \
    for (uint visited = 0u; visited < CLAIM_THREADS && claimed < p.claims;) {    \
      if (claim(range, visited == 0u, unit)) {                                   \
        f(CLAIM_SUBGROUPS ? unit_invocation(unit) : grid_position(unit));        \
        ++claimed;                                                               \
      } else {                                                                   \
        range = (range + 1u) % CLAIM_THREADS;                                    \
        ++visited;                                                               \
      }                                                                          \
    }                                                                            \
  }
