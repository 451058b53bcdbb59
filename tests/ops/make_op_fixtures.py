"""Generates every op-test fixture with PyTorch: runs generate(root) of each gen_*.py here.
Usage: make_op_fixtures.py OUTDIR"""
import importlib
import os
import sys

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "support"))
sys.path.insert(0, HERE)


def main():
    root = sys.argv[1]
    torch.set_num_threads(max(1, os.cpu_count() or 1))
    for name in sorted(os.listdir(HERE)):
        if name.startswith("gen_") and name.endswith(".py"):
            module = importlib.import_module(name[:-3])
            module.generate(root)
    with open(os.path.join(root, "stamp"), "w") as f:
        f.write("ok\n")


if __name__ == "__main__":
    main()
