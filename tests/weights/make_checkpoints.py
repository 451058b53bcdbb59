#!/usr/bin/python3
"""Writes the PyTorch checkpoints the weight-reader tests read, plus what they should contain.

Usage: make_checkpoints.py OUTDIR

For every checkpoint NAME.EXT it writes
  NAME.EXT                   torch.save output (zip or legacy format)
  NAME.expected.safetensors  each tensor's values, contiguous, in its own dtype, written by the
                             small hand-made safetensors writer below (not by the C++ code)
  NAME.listing.txt           "name DTYPE [shape] numel" per tensor, from torch.load, flattened
                             the way the C++ reader names entries
and a few hostile or corrupt files (hostile_*, bad_*) that must be refused.
Must run with Debian's python3-torch (/usr/bin/python3).
"""
import collections
import io
import json
import os
import pickle
import struct
import sys
import zipfile

import numpy as np
import torch

OUT = sys.argv[1]

DTYPE_NAMES = {
    torch.float32: "F32", torch.float16: "F16", torch.bfloat16: "BF16", torch.float64: "F64",
    torch.int64: "I64", torch.int32: "I32", torch.int16: "I16", torch.int8: "I8",
    torch.uint8: "U8", torch.bool: "BOOL",
}
NUMPY_NAMES = {"float64": "F64", "float32": "F32", "float16": "F16", "int64": "I64", "int32": "I32"}


def path(name):
    return os.path.join(OUT, name)


def values(n, dtype, scale=0.37):
    """Deterministic, sign-changing values with non-trivial bit patterns."""
    x = torch.arange(n, dtype=torch.float64).mul(scale).sin().mul(3.0)
    if dtype.is_floating_point:
        return x.to(dtype)
    return (x * 1000).round().to(dtype)


class Small(torch.nn.Module):
    """A few layer kinds, so state dicts have conv/linear/BatchNorm (with its int64 counter)."""

    def __init__(self):
        super().__init__()
        self.conv = torch.nn.Sequential(torch.nn.Conv2d(3, 4, 3), torch.nn.ReLU())
        self.bn = torch.nn.BatchNorm2d(4)
        self.fc = torch.nn.Linear(6, 2)
        with torch.no_grad():
            for i, p in enumerate(self.parameters()):
                p.copy_(values(p.numel(), torch.float32, 0.11 + i).view_as(p))
            self.bn.running_mean.copy_(values(4, torch.float32, 0.5))
            self.bn.running_var.copy_(values(4, torch.float32, 0.7).abs() + 0.5)
            self.bn.num_batches_tracked.fill_(12345678901)


def dtype_zoo():
    base = values(12, torch.float32).reshape(3, 4)
    big = values(40, torch.float32, 0.9).reshape(5, 8)
    return collections.OrderedDict([
        ("half", values(6, torch.float16).reshape(2, 3)),
        ("bfloat", values(5, torch.bfloat16)),
        ("double", values(7, torch.float64)),
        ("long", values(4, torch.int64).reshape(2, 2)),
        ("int", values(3, torch.int32)),
        ("byte", torch.tensor([0, 7, 255], dtype=torch.uint8)),
        ("flag", torch.tensor([True, False, True])),
        ("base", base),
        ("transposed", base.t()),                 # shares base's storage, strides (1, 4)
        ("slice", big[2:5, 1:7:2]),               # storage offset 17, strides (8, 2)
        ("tail", big.view(-1)[13:]),              # contiguous, storage offset 13
        ("expanded", values(3, torch.float32).view(3, 1).expand(3, 4)),  # stride 0
        ("scalar", torch.tensor(2.5)),
        ("empty", torch.zeros(0, 3)),
        ("param", torch.nn.Parameter(values(4, torch.float32, 1.3))),
        ("nested", {"inner": values(2, torch.float64), "deeper": {"x": values(3, torch.float32)}}),
        ("pairs", [values(2, torch.float32), values(1, torch.float16)]),
        ("np_array", np.array([[0.25, 0.5, 0.75], [1.0, 1.25, 1.5]])),
        ("np_fortran", np.asfortranarray(np.arange(6, dtype=np.float32).reshape(2, 3))),
        ("np_scalar", np.float64(0.125)),
        ("count", 3),
        ("label", "dtype zoo"),
    ])


# ---------------------------------------------------------------------------------------
# Expected contents, flattened the way runtime/weights/checkpoint.cpp names entries.

def flatten(obj, prefix="", top=True, out=None):
    out = collections.OrderedDict() if out is None else out
    for key, value in obj.items():
        unwrap = top and key == "state_dict" and isinstance(value, dict)
        name = prefix if unwrap else (f"{prefix}.{key}" if prefix else str(key))
        flatten_value(value, name, unwrap, out)
    return out


def flatten_value(value, name, unwrap, out):
    if isinstance(value, dict):
        flatten(value, name, unwrap, out)
    elif isinstance(value, torch.Tensor):
        add(out, name, value.detach())
    elif isinstance(value, np.ndarray):
        add(out, name, value)
    elif isinstance(value, (list, tuple)):
        if is_numeric_nest(value):
            arr = np.array(value)
            add(out, name, arr.astype(np.float64 if arr.dtype.kind == "f" or arr.size == 0 else np.int64))
        else:
            for i, item in enumerate(value):
                flatten_value(item, f"{name}.{i}", False, out)
    # plain scalars become metadata, not tensors


def is_numeric_nest(value):
    """A rectangular nest of lists/tuples of Python numbers (what the C++ reader makes a tensor)."""
    def shape_of(v):
        if isinstance(v, (list, tuple)):
            shapes = {shape_of(x) for x in v}
            if len(shapes) > 1 or None in shapes:
                return None
            return (len(v),) + (shapes.pop() if shapes else ())
        return () if isinstance(v, (int, float, bool)) and not isinstance(v, np.generic) else None
    return shape_of(value) is not None


def add(out, name, value):
    if name.startswith("module."):
        name = name[len("module."):]
    out[name] = value


def dtype_name(value):
    if isinstance(value, torch.Tensor):
        return DTYPE_NAMES[value.dtype]
    return NUMPY_NAMES[str(value.dtype)]


def raw_bytes(value):
    if isinstance(value, torch.Tensor):
        value = value.contiguous()
        if value.dtype == torch.bfloat16:
            return value.view(torch.int16).numpy().tobytes()
        return value.numpy().tobytes()
    return np.ascontiguousarray(value).tobytes()


def write_expected(name, obj):
    """A minimal safetensors writer, independent of the C++ one."""
    flat = flatten(obj)
    header, blobs, offset = {}, [], 0
    for key, value in flat.items():
        data = raw_bytes(value)
        header[key] = {"dtype": dtype_name(value), "shape": list(value.shape),
                       "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    text = json.dumps(header).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path(name + ".expected.safetensors"), "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(blobs))


def write_listing(file_name, stem):
    """What torch.load itself sees, as `weights_tool list` must print it."""
    loaded = torch.load(path(file_name))
    with open(path(stem + ".listing.txt"), "w") as f:
        for key, value in flatten(loaded).items():
            shape = "[" + ",".join(str(d) for d in value.shape) + "]"
            numel = int(np.prod(value.shape)) if len(value.shape) else 1
            f.write(f"{key} {dtype_name(value)} {shape} {numel}\n")


def save_both(stem, obj):
    """stem_zip.pt (torch >= 1.6 format) and stem_legacy.pkl (legacy), with expectations."""
    for fmt, ext, new in (("zip", "pt", True), ("legacy", "pkl", False)):
        name = f"{stem}_{fmt}"
        torch.save(obj, path(f"{name}.{ext}"), _use_new_zipfile_serialization=new)
        write_expected(name, obj)
        write_listing(f"{name}.{ext}", name)


# ---------------------------------------------------------------------------------------
# Rewritten zip archives (zip64, big-endian, compressed).

def rewrite_zip(src, dst, transform=lambda name, data: data, compression=zipfile.ZIP_STORED, zip64=False):
    saved = (zipfile.ZIP64_LIMIT, zipfile.ZIP_FILECOUNT_LIMIT)
    if zip64:  # make Python write zip64 records for everything
        zipfile.ZIP64_LIMIT, zipfile.ZIP_FILECOUNT_LIMIT = 0, 0
    try:
        with zipfile.ZipFile(path(src)) as zin, zipfile.ZipFile(path(dst), "w", compression) as zout:
            for info in zin.infolist():
                zout.writestr(info.filename, transform(info.filename, zin.read(info.filename)), compression)
    finally:
        zipfile.ZIP64_LIMIT, zipfile.ZIP_FILECOUNT_LIMIT = saved


def to_big_endian(name, data):
    if "/data/" in name:  # every storage of this fixture is float32
        return np.frombuffer(data, dtype="<f4").astype(">f4").tobytes()
    return data


def write_big_endian_fixture():
    obj = collections.OrderedDict([("a", values(6, torch.float32).reshape(2, 3)),
                                   ("b_t", values(6, torch.float32, 0.2).reshape(2, 3).t())])
    torch.save(obj, path("little_f32_zip.pt"))
    rewrite_zip("little_f32_zip.pt", "big_endian_zip.pt", to_big_endian)
    with zipfile.ZipFile(path("big_endian_zip.pt"), "a") as z:
        prefix = z.namelist()[0].split("/")[0]
        z.writestr(f"{prefix}/byteorder", "big")
    write_expected("big_endian_zip", obj)


# ---------------------------------------------------------------------------------------
# Hostile and corrupt files.

class PosixSystem:
    def __reduce__(self):
        return (os.system, ("touch " + path("PWNED"),))


def raw_global_call(module, name, arg):
    """PROTO 2, GLOBAL module.name, (arg,), REDUCE, STOP."""
    a = arg.encode()
    return (b"\x80\x02c" + module.encode() + b"\n" + name.encode() + b"\n" +
            b"X" + struct.pack("<I", len(a)) + a + b"\x85R.")


def legacy_container(main_pickle):
    parts = [pickle.dumps(0x1950a86a20f9469cfc6c, protocol=2), pickle.dumps(1001, protocol=2),
             pickle.dumps({"protocol_version": 1001, "little_endian": True,
                           "type_sizes": {"short": 2, "int": 4, "long": 4}}, protocol=2),
             main_pickle, pickle.dumps([], protocol=2)]
    return b"".join(parts)


def zip_container(main_pickle, name):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        z.writestr(f"{name}/data.pkl", main_pickle)
        z.writestr(f"{name}/version", "3\n")
    return buf.getvalue()


def write_hostile():
    payloads = {
        "os_system": raw_global_call("os", "system", "touch " + path("PWNED")),
        "builtins_eval": raw_global_call("builtins", "eval", "open('" + path("PWNED") + "', 'w')"),
        "posix_system": pickle.dumps({"x": PosixSystem()}, protocol=2),
    }
    for label, p in payloads.items():
        with open(path(f"hostile_{label}_legacy.pkl"), "wb") as f:
            f.write(legacy_container(p))
        with open(path(f"hostile_{label}_zip.pt"), "wb") as f:
            f.write(zip_container(p, f"hostile_{label}_zip"))


class StorageRef:
    def __init__(self, numel):
        self.numel = numel


class FakeTensor:
    """Pickles like a tensor, with whatever view parameters a test wants."""

    def __init__(self, numel, offset, size, stride):
        self.args = (StorageRef(numel), offset, size, stride, False, collections.OrderedDict())

    def __reduce__(self):
        return (torch._utils._rebuild_tensor_v2, self.args)


class FakeTensorPickler(pickle.Pickler):
    def persistent_id(self, obj):
        if isinstance(obj, StorageRef):
            return ("storage", torch.FloatStorage, "0", "cpu", obj.numel)
        return None


def write_bad_views():
    """Zip checkpoints whose tensor views reach outside their 4-element storage."""
    cases = {
        "offset": FakeTensor(4, 3, (2,), (1,)),
        "stride": FakeTensor(4, 0, (2, 2), (1, 3)),
        "huge_size": FakeTensor(4, 0, (1 << 62, 1 << 62), (0, 0)),
        "expand_bomb": FakeTensor(4, 0, (1 << 20, 1 << 20), (0, 0)),
        "negative": FakeTensor(4, 0, (-1,), (1,)),
        "rank_mismatch": FakeTensor(4, 0, (2, 2), (1,)),
        "numel_vs_bytes": FakeTensor(1000, 0, (4,), (1,)),
    }
    for label, tensor in cases.items():
        buf = io.BytesIO()
        FakeTensorPickler(buf, protocol=2).dump(collections.OrderedDict([("w", tensor)]))
        name = f"bad_view_{label}_zip"
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
            z.writestr(f"{name}/data.pkl", buf.getvalue())
            z.writestr(f"{name}/data/0", struct.pack("<4f", 1, 2, 3, 4))
            z.writestr(f"{name}/version", "3\n")
        open(path(name + ".pt"), "wb").write(out.getvalue())


def write_legacy_bad_count():
    """small_legacy.pkl with its last storage's element count replaced by 2^62."""
    plain = bytearray(open(path("small_legacy.pkl"), "rb").read())
    # Storages follow the pickles; walk them with the same layout rules as the reader.
    f = io.BytesIO(bytes(plain))
    for _ in range(3):
        pickle.load(f)

    class Loader(pickle.Unpickler):
        sizes = {}

        def persistent_load(self, pid):
            _, storage_type, key, _, numel, _ = pid
            Loader.sizes[key] = (numel, storage_type(0).element_size())
            return storage_type(numel)

        def find_class(self, module, name):
            return super().find_class(module, name)

    Loader(f).load()
    keys = pickle.load(f)
    pos = f.tell()
    for key in keys[:-1]:
        numel, size = Loader.sizes[key]
        pos += 8 + numel * size
    plain[pos:pos + 8] = struct.pack("<Q", 1 << 62)
    open(path("bad_count_legacy.pkl"), "wb").write(bytes(plain))


def write_zip_bad_offset():
    """small_zip.pt with one central-directory entry's local-header offset past the end."""
    data = bytearray(open(path("small_zip.pt"), "rb").read())
    cd = data.rfind(b"PK\x01\x02")  # last central directory entry
    data[cd + 42:cd + 46] = struct.pack("<I", len(data) + 1000)
    open(path("bad_offset_zip.pt"), "wb").write(bytes(data))


def main():
    os.makedirs(OUT, exist_ok=True)
    torch.manual_seed(0)
    small = Small()
    save_both("small", small.state_dict())
    wrapped = torch.nn.DataParallel(small)  # keys gain "module."
    save_both("module", wrapped.state_dict())
    save_both("nested", {"state_dict": wrapped.state_dict(),
                         "mean_L": [[0.33, 0.33, 0.33], [0.1, 0.2, 0.3]],
                         "mean_R": [[0.5, 0.25, 0.125]], "iters": 7})
    save_both("zoo", dtype_zoo())
    rewrite_zip("small_zip.pt", "zip64_zip.pt", zip64=True)
    write_expected("zip64_zip", small.state_dict())
    write_big_endian_fixture()
    write_hostile()
    open(path("bad_wrong_magic.pt"), "wb").write(
        b"\x80\x02\x8a\x0a" + b"\x00" * 10 + open(path("small_legacy.pkl"), "rb").read()[14:])
    open(path("bad_not_a_checkpoint.pt"), "wb").write(b"hello, this is text\n" * 4)
    open(path("bad_empty.pt"), "wb").write(b"")
    rewrite_zip("small_zip.pt", "bad_deflated_zip.pt", compression=zipfile.ZIP_DEFLATED)
    write_legacy_bad_count()
    write_zip_bad_offset()
    write_bad_views()


if __name__ == "__main__":
    main()
