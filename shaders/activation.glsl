// The fused epilogue activations, selected by the host's Activation code: 0 none, 1 ReLU,
// 2 LeakyReLU with `slope`. Selects rather than max(): a NaN stays NaN, as in PyTorch.
// Every shader takes the code as a specialization constant (ACT), so the branches fold away;
// with a push constant lavapipe ran all three under lane masks.
float activate(float v, uint act, float slope) {
  if (act == 1u) return v < 0.0 ? 0.0 : v;
  if (act == 2u) return v < 0.0 ? v * slope : v;
  return v;
}

vec4 activate(vec4 v, uint act, float slope) {
  if (act == 1u) return mix(v, vec4(0.0), lessThan(v, vec4(0.0)));
  if (act == 2u) return mix(v, v * slope, lessThan(v, vec4(0.0)));
  return v;
}
