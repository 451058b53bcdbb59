"""Host-side preprocessing of the DytanVO data loader (pipeline.md section 4,
pose-voflowres.md section 1.3), written without OpenCV (python3-opencv is not installed
for /usr/bin/python3 here).  `cv_resize_linear` emulates OpenCV 4.4
`resize(..., INTER_LINEAR)` per pipeline.md Appendix A:
  * float32/float64 data: exact formula (weights float32, arithmetic in the data type);
  * uint8 data: fixed-point; the vertical pass in the scalar form, or with `u8_simd=True`
    split between the 128-bit SIMD form and the scalar tail per output row exactly as
    Appendix A describes (what x86 OpenCV builds with the SSE baseline do).
"""

import math

import numpy as np
import torch


def make_intrinsics_layer(w, h, fx, fy, ox, oy):
    """[h, w, 2] float32: ch0 = (u - ox + 0.5)/fx, ch1 = (v - oy + 0.5)/fy at raw pixels.
    Intrinsics are rounded to float32 first; order: subtract o, add 0.5, divide by f."""
    f32 = np.float32
    uu, vv = np.meshgrid(np.arange(w), np.arange(h))
    lx = (uu.astype(f32) - f32(ox) + f32(0.5)) / f32(fx)
    ly = (vv.astype(f32) - f32(oy) + f32(0.5)) / f32(fy)
    return np.stack((lx, ly)).transpose(1, 2, 0).astype(f32)


def _axis_map(n_in, n_out, scale):
    d = np.arange(n_out, dtype=np.float64)
    f = ((d + 0.5) * scale - 0.5).astype(np.float32)
    s = np.floor(f).astype(np.int64)
    a = (f - s.astype(np.float32)).astype(np.float32)
    return s, a


def cv_resize_linear(img, dsize=None, fx=None, fy=None, u8_simd=False):
    """OpenCV-like bilinear resize. dsize = (out_w, out_h) or None with factors fx, fy."""
    src = np.asarray(img)
    H, W = src.shape[:2]
    if dsize is not None and tuple(dsize) != (0, 0):
        ow, oh = int(dsize[0]), int(dsize[1])
        inv_sx, inv_sy = ow / W, oh / H
    else:
        ow, oh = int(round(W * fx)), int(round(H * fy))  # OpenCV: saturate_cast (round)
        inv_sx, inv_sy = float(fx), float(fy)
    if (ow, oh) == (W, H):
        return src.copy()
    sx_scale, sy_scale = 1.0 / inv_sx, 1.0 / inv_sy
    if sx_scale == 2.0 and sy_scale == 2.0:
        raise NotImplementedError("exact x2 downscale switches to INTER_AREA in OpenCV")
    xs, xa = _axis_map(W, ow, sx_scale)
    ys, ya = _axis_map(H, oh, sy_scale)
    # columns: clamp to single taps at the borders
    lo = xs < 0
    xs[lo], xa[lo] = 0, 0
    hi = xs >= W - 1
    xs[hi], xa[hi] = W - 1, 0
    xs1 = np.minimum(xs + 1, W - 1)
    # rows: weights kept, indices clamped
    ys0 = np.clip(ys, 0, H - 1)
    ys1 = np.clip(ys + 1, 0, H - 1)

    extra = src.shape[2:]
    bshape = (1, -1) + (1,) * len(extra)
    if src.dtype == np.uint8:
        # fixed point with 11 fractional bits, scalar vertical form
        a1 = np.array([int(np.round(np.float32(v) * np.float32(2048))) for v in xa], np.int64)
        a0 = np.array([int(np.round(np.float32(1 - v) * np.float32(2048))) for v in xa], np.int64)
        single = (xa == 0)
        s = src.astype(np.int64)
        hr = s[:, xs] * a0.reshape(bshape) + s[:, xs1] * a1.reshape(bshape)
        hr[:, single] = s[:, xs[single]] * 2048
        b1 = np.array([int(np.round(np.float32(v) * np.float32(2048))) for v in ya], np.int64)
        b0 = np.array([int(np.round(np.float32(1 - v) * np.float32(2048))) for v in ya], np.int64)
        cshape = (-1,) + (1,) * (hr.ndim - 1)
        out = (b0.reshape(cshape) * hr[ys0] + b1.reshape(cshape) * hr[ys1] + (1 << 21)) >> 22
        if u8_simd:
            out = _vertical_u8_simd_split(out, hr[ys0], hr[ys1], b0, b1)
        return np.clip(out, 0, 255).astype(np.uint8)
    if src.dtype not in (np.float32, np.float64):
        raise NotImplementedError("dtype %s" % src.dtype)
    dt = src.dtype
    wa1 = xa.astype(dt).reshape(bshape)
    wa0 = (np.float32(1) - xa).astype(dt).reshape(bshape)
    hr = src[:, xs] * wa0 + src[:, xs1] * wa1
    single = (xa == 0)
    hr[:, single] = src[:, xs[single]]  # single tap: value copied (weight exactly 1)
    cshape = (-1,) + (1,) * (hr.ndim - 1)
    wb1 = ya.astype(dt).reshape(cshape)
    wb0 = (np.float32(1) - ya).astype(dt).reshape(cshape)
    return (hr[ys0] * wb0 + hr[ys1] * wb1).astype(dt)


def _vertical_u8_simd_split(scalar_out, h0, h1, b0, b1):
    """Replace the elements of each output row that OpenCV's SSE vertical pass computes
    (16-byte blocks, then one 8-byte block if more than 8 bytes remain) by the SIMD form
    ((((H0>>4)*B0)>>16) + (((H1>>4)*B1)>>16) + 2) >> 2."""
    oh = scalar_out.shape[0]
    flat_out = scalar_out.reshape(oh, -1).copy()
    n = flat_out.shape[1]
    vec = (n // 16) * 16
    if n - vec > 8:
        vec += 8
    h0 = h0.reshape(oh, -1)[:, :vec]
    h1 = h1.reshape(oh, -1)[:, :vec]
    b0 = b0.reshape(-1, 1)
    b1 = b1.reshape(-1, 1)
    simd = ((((h0 >> 4) * b0) >> 16) + (((h1 >> 4) * b1) >> 16) + 2) >> 2
    flat_out[:, :vec] = simd
    return flat_out.reshape(scalar_out.shape)


def resize_data(sample, th, tw, u8_simd=False):
    """ResizeData((th, tw)); every entry resized with cv INTER_LINEAR to (tw, th)."""
    first = sample[next(iter(sample))]
    h, w = first.shape[:2]
    if (h, w) == (th, tw):
        return sample
    return {k: (None if v is None else cv_resize_linear(v, (tw, th), u8_simd=u8_simd))
            for k, v in sample.items()}


def crop_center(sample, th, tw, u8_simd=False):
    """CropCenter((th, tw)), pipeline.md section 4.2 (first key decides)."""
    first = sample[next(iter(sample))]
    hh, ww = first.shape[:2]
    if (hh, ww) == (th, tw):
        return sample
    sh = max(1, float(th) / hh)
    sw = max(1, float(tw) / ww)
    if sh > 1 or sw > 1:
        w = int(round(ww * sw))
        h = int(round(hh * sh))
    else:
        w, h = ww, hh
    if sh != 1.0 or sw != 1.0:
        sample = resize_data(sample, h, w, u8_simd=u8_simd)
    x1 = int((w - tw) / 2)
    y1 = int((h - th) / 2)
    return {k: (None if v is None else v[y1:y1 + th, x1:x1 + tw, ...]) for k, v in sample.items()}


def downscale_flow(sample, scale=4):
    """DownscaleFlow(): only 'flow', 'intrinsic', 'fmask' are resized by 1/scale."""
    out = dict(sample)
    for k in ("flow", "intrinsic", "fmask"):
        if k in out:
            out[k] = cv_resize_linear(out[k], None, fx=1.0 / scale, fy=1.0 / scale)
    return out


def to_tensor(sample):
    """ToTensor(): float32, HWC->CHW (2-D gets a channel), /255 only for 3 channels."""
    out = {}
    for k, v in sample.items():
        d = v.astype(np.float32)
        if d.ndim == 3:
            d = d.transpose(2, 0, 1)
        elif d.ndim == 2:
            d = d.reshape((1,) + d.shape)
        if d.ndim == 3 and d.shape[0] == 3:
            d = d / np.float32(255.0)
        out[k] = torch.from_numpy(np.ascontiguousarray(d, dtype=np.float32))
    return out


def load_pair(img1_bgr, img2_bgr, H, W, fx, fy, cx, cy, kitti=False, u8_simd=False):
    """Data-loader item for one pair of raw uint8 BGR images (HWC).
    Returns dict img1/img2 [1,3,H,W], intrinsic [1,2,H/4,W/4] (batch dim added)."""
    h_raw, w_raw = img1_bgr.shape[:2]
    sample = {"img1": img1_bgr, "img2": img2_bgr,
              "intrinsic": make_intrinsics_layer(w_raw, h_raw, fx, fy, cx, cy)}
    if kitti:
        sample = resize_data(sample, H, 1226, u8_simd=u8_simd)
    sample = crop_center(sample, H, W, u8_simd=u8_simd)
    sample = downscale_flow(sample)
    t = to_tensor(sample)
    return {k: v.unsqueeze(0) for k, v in t.items()}


def postprocess_raw_mask(binary_raw, H, W, kitti=False):
    """pipeline.md section 8.4 after thresholding: float64 binary raw-size mask ->
    (resize for KITTI) -> CropCenter -> x1/4 -> float32 [1,1,h,w]."""
    s = {"segmask": np.asarray(binary_raw, dtype=np.float64)}
    if kitti:
        s = resize_data(s, H, 1226)
    s = crop_center(s, H, W)
    m = cv_resize_linear(s["segmask"], None, fx=0.25, fy=0.25)
    return torch.from_numpy(m.astype(np.float32)[None, None])


def cow_mask(h, w, rng, sigma_range=(20.0, 60.0), max_sigma=60.0, prop_range=(0.3, 0.6)):
    """Cow mask of pipeline.md section 8.2 drawn from a numpy legacy RandomState `rng`
    (p, then sigma, then h*w normals).  Returns float32 [h, w], 1 = dynamic/excluded."""
    p = rng.uniform(prop_range[0], prop_range[1])
    tau = math.sqrt(2.0) * float(torch.erfinv(torch.tensor(2 * p - 1, dtype=torch.float64)))
    sigma = np.exp(rng.uniform(math.log(sigma_range[0]), math.log(sigma_range[1])))
    noise = rng.normal(size=(h, w))
    K = int(round(max_sigma * 3) * 2 + 1)
    x = np.arange(-K, K + 1).astype(np.float32)
    g = (np.exp(-0.5 * x ** 2 / sigma ** 2) / (sigma * math.sqrt(2 * math.pi)))

    def band(n):  # G[i, j] = g(i - j) ("same" zero-padded convolution)
        idx = np.arange(n)[:, None] - np.arange(n)[None, :] + K
        return g[idx].astype(np.float64)

    s1 = noise @ band(w).T          # horizontal pass over columns
    s = band(h) @ s1                # vertical pass over rows
    thr = tau * s.std() + s.mean()
    return (s <= thr).astype(np.float32)
