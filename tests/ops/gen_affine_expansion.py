"""affine_expansion fixtures: rigidmask's optical expansion (segnet.md §4) written from the spec
with torch ops in float32 (3x3 unfold with zero padding, minus the centre, 2x2 least squares),
on flows that are locally affine plus noise (so that both sides of the error > 0.1 switch and of
the 0.5 / 2 clamps occur) and on a random one, over odd sizes and batch 2."""
import torch
import torch.nn.functional as F

from fixture_io import CaseWriter


def affine_fit(flow):
    n, _, h, w = flow.shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=flow.dtype), torch.arange(w, dtype=flow.dtype), indexing="ij")
    pref = torch.stack([xs, ys]).unsqueeze(0).expand(n, 2, h, w)
    ptar = pref + flow
    pu = F.unfold(pref, 3, padding=1).view(n, 2, 9, h, w) - pref.unsqueeze(2)
    qu = F.unfold(ptar, 3, padding=1).view(n, 2, 9, h, w) - ptar.unsqueeze(2)
    g00, g01, g11 = (pu[:, 0] * pu[:, 0]).sum(1), (pu[:, 0] * pu[:, 1]).sum(1), (pu[:, 1] * pu[:, 1]).sum(1)
    m00, m01 = (qu[:, 0] * pu[:, 0]).sum(1), (qu[:, 0] * pu[:, 1]).sum(1)
    m10, m11 = (qu[:, 1] * pu[:, 0]).sum(1), (qu[:, 1] * pu[:, 1]).sum(1)
    det = (g00 * g11 - g01 * g01).clamp(min=1e-10)
    i00, i01, i11 = g11 / det, -g01 / det, g00 / det
    a00, a01 = m00 * i00 + m01 * i01, m00 * i01 + m01 * i11
    a10, a11 = m10 * i00 + m11 * i01, m10 * i01 + m11 * i11
    rx = a00.unsqueeze(1) * pu[:, 0] + a01.unsqueeze(1) * pu[:, 1] - qu[:, 0]
    ry = a10.unsqueeze(1) * pu[:, 0] + a11.unsqueeze(1) * pu[:, 1] - qu[:, 1]
    err = (rx * rx + ry * ry).sqrt().mean(1, keepdim=True)
    e = (a00 * a11 - a10 * a01).abs().clamp(min=1e-10).sqrt().unsqueeze(1).clamp(0.5, 2)
    e = torch.where(err > 0.1, torch.ones_like(e), e)
    return e, err, -e.log()


def locally_affine_flow(n, h, w, gen, noise):
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij")
    flows = []
    for _ in range(n):
        s = 1 + (torch.rand(1, generator=gen).item() - 0.5) * 3  # scale 0-ish..2.5: both clamps
        r = (torch.rand(1, generator=gen).item() - 0.5) * 0.4
        fx = (s - 1) * (xs - w / 2) - r * (ys - h / 2)
        fy = r * (xs - w / 2) + (s - 1) * (ys - h / 2)
        flows.append(torch.stack([fx, fy]))
    flow = torch.stack(flows) + torch.randn(n, 2, h, w, generator=gen) * noise
    return flow


def generate(root):
    gen = torch.Generator().manual_seed(1234)
    writer = CaseWriter(root, "affine_expansion")
    for name, n, h, w, noise in [("smooth_9x12", 1, 9, 12, 0.01), ("noisy_batch2_13x7", 2, 13, 7, 0.05),
                                 ("vcn_quarter_36x48", 1, 36, 48, 0.02), ("vcn_level4_144x192", 1, 144, 192, 0.02), ("random_flow_8x8", 1, 8, 8, 2.0)]:
        flow = locally_affine_flow(n, h, w, gen, noise)
        e, err, neg_log = affine_fit(flow)
        writer.add(name, {}, {"flow": flow, "expansion": e, "error": err, "neg_log": neg_log})
    writer.close()
