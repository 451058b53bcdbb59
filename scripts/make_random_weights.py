"""Writes random-weight stand-ins for the released DytanVO checkpoints, in the real architectures
and key names (the PyTorch models of tests/reference), in the formats the releases use:
flownet.pkl (legacy torch.save), posenet.pkl (zip format), segnet-sf.pth (rigidmask's
{iters, state_dict, mean_L, mean_R} with 'module.' keys and aliases) and midas_v21_384.pt (a plain
state dict). The motions and masks they produce are meaningless; they exist so the whole pipeline
can be run and timed without the released weights.

Usage: make_random_weights.py OUTDIR [--seed N]"""
import argparse
import os
import sys
from collections import OrderedDict

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "reference"))
import midas_ref as mr  # noqa: E402
import segnet_ref as sr  # noqa: E402
from make_network_fixtures import init_weights  # noqa: E402
from pose_ref import VONet  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    os.makedirs(args.outdir, exist_ok=True)
    vonet = VONet()
    init_weights(vonet, args.seed)
    torch.save(vonet.flowNet.state_dict(), os.path.join(args.outdir, "flownet.pkl"),
               _use_new_zipfile_serialization=False)
    torch.save(vonet.flowPoseNet.state_dict(), os.path.join(args.outdir, "posenet.pkl"))
    segnet = sr.random_weights(sr.SegNetVCN(exp_unc=True), args.seed)
    rng = np.random.default_rng(args.seed)
    sr.save_checkpoint(segnet, os.path.join(args.outdir, "segnet-sf.pth"),
                       sr.rigidmask_mean_rows(rng.uniform(0.3, 0.5, (2, 3))),
                       sr.rigidmask_mean_rows(rng.uniform(0.3, 0.5, (3, 3))), iters=1000)
    _, midas = mr.random_midas_state(args.seed)
    torch.save(OrderedDict((k, v.detach().clone()) for k, v in midas.items()),
               os.path.join(args.outdir, "midas_v21_384.pt"))
    print("random weights written to", args.outdir, "(flownet.pkl, posenet.pkl, segnet-sf.pth, midas_v21_384.pt)")


if __name__ == "__main__":
    main()
