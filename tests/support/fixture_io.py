"""Writes op-test fixtures: one safetensors file per case with its tensors, and the case's
parameters as JSON in the safetensors metadata. Shared by every tests/ops/gen_*.py."""
import json
import os
import struct

import numpy as np

_DTYPES = {np.dtype(np.float32): "F32", np.dtype(np.int64): "I64", np.dtype(np.int32): "I32",
           np.dtype(np.uint8): "U8", np.dtype(np.float64): "F64", np.dtype(np.float16): "F16"}


def write_safetensors(path, tensors, metadata=None):
    """tensors: dict name -> numpy array (or torch tensor); written in insertion order."""
    header, blobs, offset = {}, [], 0
    if metadata:
        header["__metadata__"] = {k: str(v) for k, v in metadata.items()}
    for name, value in tensors.items():
        arr = value.detach().cpu().numpy() if hasattr(value, "detach") else np.asarray(value)
        arr = np.ascontiguousarray(arr)
        data = arr.astype(arr.dtype.newbyteorder("<"), copy=False).tobytes()
        header[name] = {"dtype": _DTYPES[arr.dtype], "shape": list(arr.shape),
                        "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    text = json.dumps(header).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)


class CaseWriter:
    """Collects the cases of one op into DIR/<op>/<case>.safetensors and DIR/<op>/cases.txt."""

    def __init__(self, root, op):
        self.dir = os.path.join(root, op)
        os.makedirs(self.dir, exist_ok=True)
        self.names = []

    def add(self, name, params, tensors):
        write_safetensors(os.path.join(self.dir, name + ".safetensors"), tensors,
                          {"params": json.dumps(params)})
        self.names.append(name)

    def close(self):
        with open(os.path.join(self.dir, "cases.txt"), "w") as f:
            f.write("\n".join(self.names) + "\n")
