// The Winograd transform positions interleaved texel by texel in sets of `set` (see
// runtime/ops/winograd.h): the texel of channel quad `quad` (of `quads` per position) at `pixel`
// (of `pixels`) for position `k` is [k / set][quad][pixel][k % set]. The input transform stores V
// so, the GEMM (conv2d's INTERLEAVE) reads it and writes its products so, and the output
// transform reads those. With sets of 1 it is the plain [k][quad][pixel].
uint set_texel(uint k, uint set, uint quads, uint quad, uint pixels, uint pixel) {
  return set * (((k / set) * quads + quad) * pixels + pixel) + k % set;
}
