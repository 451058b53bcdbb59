"""Soak: `dytanvo run` over 500 frame pairs (320x576, one pass, no mask) keeps its resident memory
flat after warm-up, and its motions equal those of the same frames run as two halves.

On lavapipe device memory is host memory, so the process's RSS holds both; it is sampled from
/proc while the run goes, against the pairs written to motions.txt so far. After WARMUP pairs
the RSS may not rise by more than GROWTH_BOUND_MIB in all, nor trend upwards by more than
SLOPE_BOUND_KIB per pair (least squares): a leak of one small staging buffer per pair breaks it.
The whole run goes through the logging test layer (tests/support/fault_layer.cpp), which sees
every device allocation: after warm-up there must be none, and none freed, until the end.

Usage: check_soak.py DYTANVO_BINARY FIXTURE_DIR FAULT_LAYER_DIR WORK_DIR"""
import json
import os
import shutil
import subprocess
import sys
import time

import cv2
import numpy as np

PAIRS = 500
WIDTH, HEIGHT = 576, 320
WARMUP = 40
GROWTH_BOUND_MIB = 16.0
SLOPE_BOUND_KIB = 8.0

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def write_frames(folder):
    """A smooth random scene panned by a sub-pixel-varying step: every pair has motion to find."""
    os.makedirs(folder)
    rng = np.random.default_rng(7)
    scene = cv2.resize(rng.integers(0, 255, (90, 240, 3), dtype=np.uint8), (WIDTH * 4, HEIGHT + 64),
                       interpolation=cv2.INTER_CUBIC)
    for i in range(PAIRS + 1):
        x = int(round(i * 2.5 + 8 * np.sin(i / 9.0))) % (WIDTH * 3)
        y = 32 + int(round(6 * np.sin(i / 13.0)))
        cv2.imwrite(os.path.join(folder, "%06d.jpg" % i), scene[y:y + HEIGHT, x:x + WIDTH],
                    [cv2.IMWRITE_JPEG_QUALITY, 92])


def rss_mib(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return None


def lines(path):
    try:
        with open(path) as f:
            return f.read().count("\n")
    except FileNotFoundError:
        return 0


def run(binary, args, out, sample=False, env=None):
    cmd = [binary, "run", "--quiet", "--size", "%dx%d" % (HEIGHT, WIDTH), "--init-mask", "none", "--out", out] + args
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    samples = []
    while p.poll() is None:
        if sample:
            pairs, rss = lines(os.path.join(out, "motions.txt")), rss_mib(p.pid)
            if rss is not None:
                samples.append((pairs, rss))
        time.sleep(0.25)
    log = p.stdout.read()
    check(p.returncode == 0 and "[vulkan validation]" not in log,
          "dytanvo run %s exits 0%s" % (os.path.basename(args[1]), "" if p.returncode == 0 else "\n" + log[-2000:]))
    return samples


def check_device_memory(log):
    """The layer's log has a line per allocation, free and fence wait, each with the device bytes
    held and the waits so far; the pairs all take the same number of waits."""
    events = [(l.split()[0], int(l.split()[3]), int(l.split()[5])) for l in open(log)]
    total_waits = max(w for _, _, w in events)
    warm = total_waits * WARMUP // PAIRS
    changes = [e for e in events if e[0] in ("alloc", "free") and warm <= e[2] < total_waits]
    held = [live for event, live, w in events if w == warm]
    check(not changes, "no device memory allocated or freed from pair %d to the end (%d changes)" % (WARMUP, len(changes)))
    check(bool(held), "device memory held after warm-up: %.1f MiB" % (held[-1] / 2**20 if held else -1))


def main():
    binary, fixture, layer_dir, work = sys.argv[1:5]
    shutil.rmtree(work, ignore_errors=True)
    frames = os.path.join(work, "frames")
    write_frames(frames)
    names = sorted(os.listdir(frames))
    halves = []
    for k, part in enumerate((names[:PAIRS // 2 + 1], names[PAIRS // 2:])):
        folder = os.path.join(work, "half%d" % k)
        os.makedirs(folder)
        for n in part:
            os.symlink(os.path.join(frames, n), os.path.join(folder, n))
        halves.append(folder)
    weights = ["--vo-weights", os.path.join(fixture, "vonet.safetensors"), "--intrinsics", "288,288,288,160"]

    device_log = os.path.join(work, "device_memory.log")
    env = dict(os.environ, VK_LAYER_PATH=os.pathsep.join([layer_dir, "/usr/share/vulkan/explicit_layer.d"]),
               VK_INSTANCE_LAYERS="VK_LAYER_DYTANVO_fault_injection", DYTANVO_FAULT_LOG=device_log)
    t0 = time.time()
    samples = run(binary, ["--images", frames] + weights, os.path.join(work, "full"), sample=True, env=env)
    seconds = time.time() - t0
    check_device_memory(device_log)
    full = open(os.path.join(work, "full", "motions.txt")).read().splitlines()
    check(len(full) == PAIRS, "%d pairs in %.0f s" % (len(full), seconds))
    steady = [(p, r) for p, r in samples if WARMUP <= p < PAIRS]
    check(len(steady) >= 20, "%d RSS samples after the %d warm-up pairs" % (len(steady), WARMUP))
    if len(steady) >= 2:
        pairs = np.array([p for p, _ in steady], float)
        rss = np.array([r for _, r in steady])
        growth = rss.max() - rss[0]
        slope = np.polyfit(pairs, rss, 1)[0] * 1024 if np.ptp(pairs) > 0 else 0.0
        print("RSS at pair %d: %.1f MiB; max after it %.1f MiB; trend %.2f KiB/pair" % (pairs[0], rss[0], rss.max(), slope))
        with open(os.path.join(work, "soak.json"), "w") as f:
            json.dump({"pairs": len(full), "seconds": seconds, "rss_at_warmup_mib": rss[0], "rss_max_mib": rss.max(),
                       "trend_kib_per_pair": slope, "samples": samples}, f)
        check(growth <= GROWTH_BOUND_MIB, "RSS rises %.1f MiB after warm-up (bound %.0f)" % (growth, GROWTH_BOUND_MIB))
        check(slope <= SLOPE_BOUND_KIB, "RSS trend %.2f KiB per pair (bound %.0f)" % (slope, SLOPE_BOUND_KIB))

    parts = []
    for k, folder in enumerate(halves):
        run(binary, ["--images", folder] + weights, os.path.join(work, "part%d" % k))
        parts += open(os.path.join(work, "part%d" % k, "motions.txt")).read().splitlines()
    check(parts == full, "the two halves' motions equal the whole run's (%d of %d lines equal)"
          % (sum(a == b for a, b in zip(parts, full)), len(full)))
    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
