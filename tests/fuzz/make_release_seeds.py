"""Fuzzing seeds in the released checkpoints' formats: flownet.pkl (legacy torch.save), posenet.pkl
and vonet_ft.pkl (zip), segnet-sf.pth and segnet-kitti.pth (rigidmask's {iters, state_dict,
mean_L, mean_R} with 'module.' keys, alias keys sharing storage and NumPy rows in the means),
midas_v21_384.pt (a plain state dict), each also as safetensors. Every key, dtype, rank and storage
sharing is the real one; every tensor is shrunk to one element per storage (all dimensions 1),
so that a seed is tens of kilobytes and the fuzzer reaches the manifest checks quickly.

Usage: make_release_seeds.py OUTDIR"""
import json
import os
import struct
import sys
from collections import OrderedDict

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "reference"))
import midas_ref as mr  # noqa: E402
import segnet_ref as sr  # noqa: E402
from pose_ref import VONet  # noqa: E402


def shrunk(state):
    """Each tensor as a rank-preserving one-element tensor; keys sharing a storage share it still."""
    by_storage = {}
    out = OrderedDict()
    for name, t in state.items():
        key = t.untyped_storage().data_ptr() if hasattr(t, "untyped_storage") else t.storage().data_ptr()
        if key not in by_storage:
            by_storage[key] = torch.full((1,) * t.dim(), 0.25, dtype=t.dtype) if t.dtype.is_floating_point \
                else torch.ones((1,) * t.dim(), dtype=t.dtype)
        out[name] = by_storage[key]
    return out


def save_safetensors(state, path, metadata=None):
    """The safetensors layout written by hand (no safetensors package needed): tensors in order,
    aliases as copies, as safetensors has no sharing."""
    dtypes = {torch.float32: "F32", torch.float16: "F16", torch.int64: "I64", torch.float64: "F64"}
    header, blobs, offset = {}, [], 0
    for name, t in state.items():
        data = t.contiguous().numpy().tobytes()
        header[name] = {"dtype": dtypes[t.dtype], "shape": list(t.shape), "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    if metadata:
        header["__metadata__"] = metadata
    text = json.dumps(header).encode()
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(blobs))


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(0)
    vonet = VONet()
    flownet, posenet, both = (shrunk(m.state_dict()) for m in (vonet.flowNet, vonet.flowPoseNet, vonet))
    torch.save(flownet, os.path.join(out, "flownet.pkl"), _use_new_zipfile_serialization=False)
    torch.save(posenet, os.path.join(out, "posenet.pkl"))
    torch.save(both, os.path.join(out, "vonet_ft.pkl"))
    for name, state in (("flownet", flownet), ("posenet", posenet), ("vonet_ft", both)):
        save_safetensors(state, os.path.join(out, name + ".safetensors"))
    rng = np.random.default_rng(0)
    for variant, exp_unc in (("segnet-sf", True), ("segnet-kitti", False)):
        sd = shrunk(OrderedDict(("module." + k, v) for k, v in sr.SegNetVCN(exp_unc=exp_unc).state_dict().items()))
        means = [sr.rigidmask_mean_rows(rng.uniform(0.3, 0.5, (2, 3))) for _ in range(2)]
        torch.save({"iters": 1000, "state_dict": sd, "mean_L": means[0], "mean_R": means[1]},
                   os.path.join(out, variant + ".pth"))
        flat = OrderedDict(sd)
        for side, rows in zip(("mean_L", "mean_R"), means):
            for i, row in enumerate(rows):
                flat["%s.%d" % (side, i)] = torch.tensor(np.asarray(row, dtype=np.float32))
        save_safetensors(flat, os.path.join(out, variant + ".safetensors"), {"iters": "1000"})
    midas = shrunk(mr.MidasNet().state_dict())
    torch.save(midas, os.path.join(out, "midas_v21_384.pt"))
    save_safetensors(midas, os.path.join(out, "midas_v21_384.safetensors"))
    print("release-format seeds in", out, ":", ", ".join(sorted(os.listdir(out))))


if __name__ == "__main__":
    main()
