"""warp fixtures: backward warps built exactly as the references do (base grid + flow*s,
normalise by max(size-1, 1), F.grid_sample bilinear / zeros / align_corners=True), for the
PWC-Net variant (mask from a warped ones image, < 0.9999 -> 0, > 0 -> 1) and the rigidmask
WarpModule (mask |gx| < 1 AND |gy| < 1). Odd shapes, batch 2, views, NaN/Inf, flows that hit
the grid and the borders exactly, flows that land on the 0.9999 threshold, and the PWC-Net
warps at levels 5..2 (448x640) with their scales."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter


def warp_ref(x, flo, s, mode):
    b, c, h, w = x.shape
    xx = torch.arange(0, w).view(1, -1).repeat(h, 1)
    yy = torch.arange(0, h).view(-1, 1).repeat(1, w)
    xx = xx.view(1, 1, h, w).repeat(b, 1, 1, 1)
    yy = yy.view(1, 1, h, w).repeat(b, 1, 1, 1)
    grid = torch.cat((xx, yy), 1).float()
    vgrid = grid + flo * s
    vgrid[:, 0, :, :] = 2.0 * vgrid[:, 0, :, :].clone() / max(w - 1, 1) - 1.0
    vgrid[:, 1, :, :] = 2.0 * vgrid[:, 1, :, :].clone() / max(h - 1, 1) - 1.0
    vgrid = vgrid.permute(0, 2, 3, 1)
    out = F.grid_sample(x, vgrid, mode="bilinear", padding_mode="zeros", align_corners=True)
    if mode == "pwc":
        mask = F.grid_sample(torch.ones_like(x), vgrid, mode="bilinear", padding_mode="zeros", align_corners=True)
        mask[mask < 0.9999] = 0
        mask[mask > 0] = 1
        return out * mask, mask[:, :1].contiguous()
    mask = ((vgrid[:, :, :, 0].abs() < 1) * (vgrid[:, :, :, 1].abs() < 1)) > 0
    return out * mask.unsqueeze(1).float(), mask.unsqueeze(1).float()


def random_flow(n, h, w, spread, gen):
    return torch.randn(n, 2, h, w, generator=gen) * spread


def integer_flow(n, h, w, gen):
    return torch.randint(-3, 4, (n, 2, h, w), generator=gen).float()


def threshold_flow(n, h, w, gen):
    """Displacements that put samples at, just inside and just outside the places where the
    masks switch: ix = -1e-4 (the PWC threshold: weight sum 1 + ix = 0.9999), ix = W-1 + 1e-4,
    ix = W-1 exactly (valid), ix = 0 exactly, and the same for y, mixed with random pixels."""
    flo = torch.randn(n, 2, h, w, generator=gen) * 0.3
    xs = torch.arange(w).float().view(1, w).expand(h, w)
    ys = torch.arange(h).float().view(h, 1).expand(h, w)
    eps = [-1e-4, -0.99e-4, -1.01e-4, -0.5e-4, -2e-4, 0.0, 1e-4, -1e-7]
    pick = torch.randint(0, 3, (n, 2, h, w), generator=gen)
    e = torch.tensor(eps)[torch.randint(0, len(eps), (n, 2, h, w), generator=gen)]
    for b in range(n):
        # target 0 + e (left / top border) or size-1 - e (right / bottom border)
        fx_left, fx_right = -xs + e[b, 0], (w - 1) - xs - e[b, 0]
        fy_top, fy_bottom = -ys + e[b, 1], (h - 1) - ys - e[b, 1]
        flo[b, 0] = torch.where(pick[b, 0] == 0, fx_left, torch.where(pick[b, 0] == 1, fx_right, flo[b, 0]))
        flo[b, 1] = torch.where(pick[b, 1] == 0, fy_top, torch.where(pick[b, 1] == 1, fy_bottom, flo[b, 1]))
    return flo


def warp_case(writer, name, n, c, h, w, s, mode, flo, gen, poison=False, slice_before=0, slice_after=0, x_before=0,
              x_after=0, f_before=0, f_after=0, write_mask=True):
    x = torch.randn(n, c, h, w, generator=gen)
    if poison:
        x[0, 0, 1, 1] = float("nan")
        x[0, c - 1, h - 2, w - 2] = float("inf")
        x[n - 1, 0, 0, 0] = float("-inf")
        flo[0, 0, 2, 2] = float("nan")
        flo[n - 1, 1, h - 1, 1] = float("inf")
    y, mask = warp_ref(x, flo, s, mode)
    params = {"scale": s, "mode": mode, "slice_before": slice_before, "slice_after": slice_after,
              "x_before": x_before, "x_after": x_after, "f_before": f_before, "f_after": f_after,
              "write_mask": write_mask}
    writer.add(name, params, {"x": x, "flow": flo, "expected": y, "expected_mask": mask})


PWC = [  # level, C, h, w, scale
    (5, 128, 14, 20, 0.625), (4, 96, 28, 40, 1.25), (3, 64, 56, 80, 2.5), (2, 32, 112, 160, 5.0),
]


def generate(root):
    gen = torch.Generator().manual_seed(99)
    writer = CaseWriter(root, "warp")
    for mode in ("pwc", "rigid"):
        m = mode
        warp_case(writer, f"{m}_c3_7x9_random", 1, 3, 7, 9, 1.0, mode, random_flow(1, 7, 9, 2.0, gen), gen)
        warp_case(writer, f"{m}_c13_11x6_scaled", 1, 13, 11, 6, 2.5, mode, random_flow(1, 11, 6, 1.0, gen), gen)
        warp_case(writer, f"{m}_c5_9x10_integer", 1, 5, 9, 10, 1.0, mode, integer_flow(1, 9, 10, gen), gen)
        warp_case(writer, f"{m}_c4_6x8_zero_flow", 1, 4, 6, 8, 1.0, mode, torch.zeros(1, 2, 6, 8), gen)
        warp_case(writer, f"{m}_c4_8x7_half_pixel", 1, 4, 8, 7, 0.5, mode, integer_flow(1, 8, 7, gen), gen)
        warp_case(writer, f"{m}_c6_13x17_threshold", 1, 6, 13, 17, 1.0, mode, threshold_flow(1, 13, 17, gen), gen)
        warp_case(writer, f"{m}_c1_1x9_one_row", 1, 1, 1, 9, 1.0, mode, random_flow(1, 1, 9, 1.5, gen), gen)
        warp_case(writer, f"{m}_c2_5x1_one_col", 1, 2, 5, 1, 1.0, mode, random_flow(1, 5, 1, 1.5, gen), gen)
        warp_case(writer, f"{m}_c70_5x7_many_channels", 1, 70, 5, 7, 1.25, mode, random_flow(1, 5, 7, 2.0, gen), gen)
        warp_case(writer, f"{m}_batch2_views", 2, 7, 9, 11, 0.625, mode, random_flow(2, 9, 11, 4.0, gen), gen,
                  slice_before=3, slice_after=2, x_before=1, x_after=4, f_before=209, f_after=2)
        warp_case(writer, f"{m}_nan_inf", 2, 3, 6, 7, 1.0, mode, random_flow(2, 6, 7, 1.5, gen), gen, poison=True)
        warp_case(writer, f"{m}_no_mask_output", 1, 3, 5, 6, 5.0, mode, random_flow(1, 5, 6, 0.5, gen), gen,
                  write_mask=False)
    # rigidmask at its level sizes (576x768 input): conv5..conv2 features, up_flow = 2*BL(flow)
    for c, h, w in ((128, 18, 24), (128, 36, 48), (64, 72, 96), (64, 144, 192)):
        warp_case(writer, f"rigid_level_c{c}_{h}x{w}", 1, c, h, w, 2.0, "rigid", random_flow(1, h, w, 1.0, gen), gen)
    for level, c, h, w, s in PWC:
        # up-flow in network units (input pixels / 20); |flow*s| of a few level pixels
        warp_case(writer, f"pwc_warp{level}_c{c}_{h}x{w}_s" + str(s).replace(".", "p"), 1, c, h, w, s, "pwc",
                  random_flow(1, h, w, 2.0 / s, gen), gen, f_before={5: 209, 4: 177, 3: 145, 2: 113}[level],
                  f_after=2, write_mask=False)
    writer.close()
