// The per-pass camera geometry of the rigidity costs (runtime/ops/rigidity_costs.h,
// RigidityGeometry::pack): float32 words, 3x3 matrices row-major. Declared by the including
// shader as `float g[]`.
const uint kKinv = 0u, kKinvN = 9u, kH01 = 18u, kH01Inv = 27u, kF = 36u, kRot = 45u;
const uint kTrans = 54u, kEpipole = 57u, kSignTz = 59u, kScaleX = 60u, kScaleY = 61u;

mat3 geometry_mat3(uint at) {  // row-major words -> GLSL column-major matrix
  return transpose(mat3(g[at], g[at + 1u], g[at + 2u], g[at + 3u], g[at + 4u], g[at + 5u], g[at + 6u], g[at + 7u],
                        g[at + 8u]));
}
// Row i of A times v, summed left to right (as a 3x3 @ 3xN matmul).
vec3 mat_vec(mat3 A, vec3 v) {
  return vec3(A[0][0] * v.x + A[1][0] * v.y + A[2][0] * v.z, A[0][1] * v.x + A[1][1] * v.y + A[2][1] * v.z,
              A[0][2] * v.x + A[1][2] * v.y + A[2][2] * v.z);
}
vec3 mat_vec_t(mat3 A, vec3 v) {  // A^T v
  return vec3(A[0][0] * v.x + A[0][1] * v.y + A[0][2] * v.z, A[1][0] * v.x + A[1][1] * v.y + A[1][2] * v.z,
              A[2][0] * v.x + A[2][1] * v.y + A[2][2] * v.z);
}
