"""Writes op-test fixtures: one safetensors file per case with its tensors, and the case's
parameters as JSON in the safetensors metadata. Shared by every tests/ops/gen_*.py."""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))
from safetensors_io import save_file  # noqa: E402


class CaseWriter:
    """Collects the cases of one op into DIR/<op>/<case>.safetensors and DIR/<op>/cases.txt."""

    def __init__(self, root, op):
        self.dir = os.path.join(root, op)
        os.makedirs(self.dir, exist_ok=True)
        self.names = []

    def add(self, name, params, tensors):
        save_file(tensors, os.path.join(self.dir, name + ".safetensors"), {"params": json.dumps(params)})
        self.names.append(name)

    def close(self):
        with open(os.path.join(self.dir, "cases.txt"), "w") as f:
            f.write("\n".join(self.names) + "\n")
