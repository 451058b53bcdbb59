// Workgroups claimed at run time (Dispatch::balanced, runtime/program.cpp): on CPU drivers the
// program dispatches a few persistent workgroups per driver thread, which the driver runs one
// after another on that thread, and each claims the grid's workgroups one at a time (at most
// p.claims of them: lavapipe stops an invocation's loops after 65535 iterations in all), so a
// thread slowed by other work on its core does fewer of them.
// The grid is cut into one contiguous range per thread. A thread's workgroups first claim its
// own range from the front; when that is done they take over the other ranges from their back,
// so every thread walks through consecutive workgroups (those that share inputs run back to back).
// A range's counter holds the claims from its front in its low 16 bits and those from its back
// in its high 16 bits: a claim wins while the two together stay below the range's size.
//
// The including shader defines BALANCED_CONSTANT_ID (the specialization constant after its
// own) and BALANCED_BINDING (the binding after its own), ends its push-constant block `p` with
// the words the program appends, `uint grid_x, grid_y, grid_z, counter_base, claims;` (the grid,
// the first of its counters, the claims per workgroup), and has BALANCED_MAIN(f) define main()
// around its workgroup function
// f(uvec3 workgroup). Needs GL_KHR_shader_subgroup_ballot enabled (before any declaration) and
// workgroups of one subgroup (the claim is one lane's, broadcast to the others).

// 0: the plain grid (gl_WorkGroupID); else the persistent workgroups, one per driver thread.
layout(constant_id = BALANCED_CONSTANT_ID) const uint CLAIM_THREADS = 0;
layout(std430, binding = BALANCED_BINDING) coherent buffer ClaimCounters { uint claim_counters[]; };

// The workgroup `range`'s counter gives next, or none (false) once its range is used up.
bool claim(uint range, bool from_front, out uint workgroup) {
  const uint total = p.grid_x * p.grid_y * p.grid_z;
  const uint first = total / CLAIM_THREADS * range + min(range, total % CLAIM_THREADS);
  const uint end = first + total / CLAIM_THREADS + (range < total % CLAIM_THREADS ? 1u : 0u);
  uint before = 0u;
  if (subgroupElect()) before = atomicAdd(claim_counters[p.counter_base + range], from_front ? 1u : 0x10000u);
  before = subgroupBroadcastFirst(before);
  const uint fronts = before & 0xffffu, backs = before >> 16;
  workgroup = from_front ? first + fronts : end - 1u - backs;
  return fronts + backs < end - first;
}

uvec3 grid_position(uint workgroup) {
  return uvec3(workgroup % p.grid_x, (workgroup / p.grid_x) % p.grid_y, workgroup / (p.grid_x * p.grid_y));
}

// Claims its thread's range from the front, then each other range in turn from the back, until
// all are used up (a used-up range stays so) or it has claimed p.claims workgroups. (The
// persistent workgroups of one thread are consecutive: gl_NumWorkGroups.x / CLAIM_THREADS each.)
#define BALANCED_MAIN(run_workgroup)                                              \
  void main() {                                                                  \
    if (CLAIM_THREADS == 0u) {                                                   \
      run_workgroup(gl_WorkGroupID);                                             \
      return;                                                                    \
    }                                                                            \
    uint range = gl_WorkGroupID.x * CLAIM_THREADS / gl_NumWorkGroups.x;          \
    uint workgroup, claimed = 0u;                                                \
    for (uint visited = 0u; visited < CLAIM_THREADS && claimed < p.claims;) {    \
      if (claim(range, visited == 0u, workgroup)) {                              \
        run_workgroup(grid_position(workgroup));                                 \
        ++claimed;                                                               \
      } else {                                                                   \
        range = (range + 1u) % CLAIM_THREADS;                                    \
        ++visited;                                                               \
      }                                                                          \
    }                                                                            \
  }
