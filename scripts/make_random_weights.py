"""Writes random-weight stand-ins for the released DytanVO checkpoints, in the real architectures
and key names (the PyTorch models of tests/reference), in the formats the releases use:
flownet.pkl (legacy torch.save) and posenet.pkl (zip format). The motion they produce is
meaningless; they exist so the pipeline can be run and timed without the released weights.

Usage: make_random_weights.py OUTDIR [--seed N]"""
import argparse
import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "reference"))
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
    print("random weights written to", args.outdir, "(flownet.pkl, posenet.pkl)")


if __name__ == "__main__":
    main()
