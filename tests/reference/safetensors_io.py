"""Minimal hand-written safetensors reader/writer (no third-party safetensors package).

File layout written by `save_file`:
  * 8 bytes: little-endian uint64 N = length of the JSON header in bytes
  * N bytes: UTF-8 JSON object; one entry per tensor, in insertion order,
    {"dtype": "F32", "shape": [...], "data_offsets": [begin, end]} with offsets relative
    to the start of the data section, plus an optional "__metadata__" entry whose values
    are all strings.  The header is padded with trailing spaces so that 8 + N is a
    multiple of 8.
  * the data section: each tensor's bytes, C-contiguous, little-endian, back to back in
    header order (no gaps).

Accepted inputs: numpy arrays, torch tensors, numpy/python scalars (stored as 0-d).
"""

import json
import struct
from collections import OrderedDict

import numpy as np

# numpy dtype -> safetensors dtype string
_NP_TO_ST = OrderedDict([
    (np.dtype(np.float64), "F64"),
    (np.dtype(np.float32), "F32"),
    (np.dtype(np.float16), "F16"),
    (np.dtype(np.int64), "I64"),
    (np.dtype(np.int32), "I32"),
    (np.dtype(np.int16), "I16"),
    (np.dtype(np.int8), "I8"),
    (np.dtype(np.uint64), "U64"),
    (np.dtype(np.uint32), "U32"),
    (np.dtype(np.uint16), "U16"),
    (np.dtype(np.uint8), "U8"),
    (np.dtype(np.bool_), "BOOL"),
])
_ST_TO_NP = {v: k for k, v in _NP_TO_ST.items()}
# bf16 has no numpy dtype: read back as raw uint16 bit patterns.
_ST_TO_NP["BF16"] = np.dtype(np.uint16)


def _to_numpy(value):
    """Return (C-contiguous little-endian numpy array, safetensors dtype string)."""
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is always present here
        torch = None
    if torch is not None and isinstance(value, torch.Tensor):
        t = value.detach().cpu().contiguous()
        if t.dtype == torch.bfloat16:
            arr = t.view(torch.int16).numpy().view(np.uint16)
            return np.array(arr, dtype="<u2", order="C"), "BF16"
        arr = t.numpy()
    else:
        arr = np.asarray(value)
    if arr.dtype not in _NP_TO_ST:
        raise TypeError("unsupported dtype %s" % arr.dtype)
    st = _NP_TO_ST[arr.dtype]
    # (np.ascontiguousarray would turn 0-d arrays into 1-d ones)
    arr = np.array(arr, dtype=arr.dtype.newbyteorder("<"), order="C", copy=True)
    return arr, st


def serialize(tensors, metadata=None):
    """Serialize an ordered mapping name -> array to bytes."""
    header = OrderedDict()
    if metadata:
        md = OrderedDict()
        for k, v in metadata.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise TypeError("__metadata__ keys and values must be strings")
            md[k] = v
        header["__metadata__"] = md
    blobs = []
    offset = 0
    for name, value in tensors.items():
        if name == "__metadata__":
            raise ValueError("reserved tensor name")
        arr, st = _to_numpy(value)
        raw = arr.tobytes(order="C")
        header[name] = OrderedDict([
            ("dtype", st),
            ("shape", [int(d) for d in arr.shape]),
            ("data_offsets", [offset, offset + len(raw)]),
        ])
        blobs.append(raw)
        offset += len(raw)
    hjson = json.dumps(header, separators=(",", ":")).encode("utf-8")
    pad = (-(8 + len(hjson))) % 8
    hjson += b" " * pad
    return struct.pack("<Q", len(hjson)) + hjson + b"".join(blobs)


def save_file(tensors, path, metadata=None):
    data = serialize(tensors, metadata)
    with open(path, "wb") as f:
        f.write(data)


def deserialize(data):
    """Parse bytes -> (OrderedDict name -> numpy array, metadata dict or {})."""
    if len(data) < 8:
        raise ValueError("file too short")
    (n,) = struct.unpack("<Q", data[:8])
    if 8 + n > len(data):
        raise ValueError("header length exceeds file size")
    header = json.loads(data[8:8 + n].decode("utf-8"), object_pairs_hook=OrderedDict)
    metadata = header.pop("__metadata__", None) or {}
    body = memoryview(data)[8 + n:]
    out = OrderedDict()
    # order tensors by their data offset (the on-disk order)
    for name, info in sorted(header.items(), key=lambda kv: kv[1]["data_offsets"][0]):
        dt = _ST_TO_NP[info["dtype"]].newbyteorder("<")
        shape = tuple(int(d) for d in info["shape"])
        b, e = info["data_offsets"]
        count = int(np.prod(shape, dtype=np.int64)) if shape else 1
        if e - b != count * dt.itemsize or e > len(body) or b < 0 or b > e:
            raise ValueError("bad data_offsets for %s" % name)
        arr = np.frombuffer(body[b:e], dtype=dt).reshape(shape)
        out[name] = arr.astype(dt.newbyteorder("="), copy=True)
    return out, dict(metadata)


def load_file(path, with_metadata=False):
    with open(path, "rb") as f:
        data = f.read()
    tensors, md = deserialize(data)
    return (tensors, md) if with_metadata else tensors


def load_torch(path, with_metadata=False):
    """Like load_file but returns torch tensors (BF16 stays as raw uint16 numpy)."""
    import torch
    tensors, md = deserialize(open(path, "rb").read())
    conv = OrderedDict()
    for k, v in tensors.items():
        conv[k] = torch.from_numpy(v) if v.dtype != np.uint16 else v
    return (conv, md) if with_metadata else conv
