// Element type of the storage buffers that hold tensors. Every shader is compiled twice: as is
// (fp32) and with DYTANVO_FP16 defined (fp16 storage: tensors are IEEE halves in memory, all
// arithmetic stays fp32). Loads convert with float()/vec2()/vec4(), stores with store_t()/store_t2()/store_t4().
// Texel-buffer reads need nothing: the view's format (R16F or R32F) does the conversion.
#ifdef DYTANVO_FP16
#extension GL_EXT_shader_16bit_storage : require
#define store_t float16_t
#define store_t2 f16vec2
#define store_t4 f16vec4
#else
#define store_t float
#define store_t2 vec2
#define store_t4 vec4
#endif
#ifdef DYTANVO_WIDE_STORES  // the _wide variants (fp32 only)
#extension GL_ARB_gpu_shader_int64 : require
// Floats a and b as one 64-bit word, a in the low half: in memory (little-endian) a, then b.
uint64_t wide(float a, float b) { return packUint2x32(uvec2(floatBitsToUint(a), floatBitsToUint(b))); }
u64vec2 wide2(vec4 v) { return u64vec2(wide(v.x, v.y), wide(v.z, v.w)); }
u64vec4 wide4(vec4 a, vec4 b) { return u64vec4(wide(a.x, a.y), wide(a.z, a.w), wide(b.x, b.y), wide(b.z, b.w)); }
#endif
