"""`dytanvo run` on a device that fails: the test layer of tests/support/fault_layer.cpp gives
lavapipe a small memory heap, or loses the device at a chosen fence wait, as real GPUs do and
lavapipe never does, or hides every device. With the validation layer on throughout:

- no Vulkan driver, or a driver with no device: exit 1, one line saying so and what to install;
  no output folder is made;
- out of device memory: exit 1 before any frame pair, one message naming the buffer, the memory
  it needed, the memory already held and the heap's size; no output folder is made;
- a lost device at the fourth frame pair of six frames: exit 1, the message names
  VK_ERROR_DEVICE_LOST and the pair; the three motions before it, the trajectories and the
  metrics against the ground truth's first four poses are kept, and equal a healthy run's;
- a healthy run allocates no device memory after its first frame pair.

Usage: check_faults.py DYTANVO FIXTURE_DIR FAULT_LAYER_DIR WORK_DIR"""
import json
import os
import re
import shutil
import subprocess
import sys

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def layer_env(layer_dir, **settings):
    env = dict(os.environ)
    env["DYTANVO_VALIDATION"] = "1"
    env["VK_LAYER_PATH"] = os.pathsep.join([layer_dir, "/usr/share/vulkan/explicit_layer.d"])
    env["VK_INSTANCE_LAYERS"] = "VK_LAYER_DYTANVO_fault_injection"
    for key, value in settings.items():
        env["DYTANVO_FAULT_" + key] = str(value)
    return env


def run(binary, args, env):
    p = subprocess.run([binary, "run", "--quiet"] + args, capture_output=True, text=True, env=env)
    log = p.stdout + p.stderr
    check("Validation" not in log and "VUID" not in log, "no validation message: " + " ".join(args)[:100])
    return p.returncode, log


def read_log(path):
    """The layer's log: (event, bytes, wait count) per line."""
    events = []
    for line in open(path):
        event, size, _, _, _, wait = line.split()
        events.append((event, int(size), int(wait)))
    return events


def sequence(frames, work, count):
    folder = os.path.join(work, "frames%d" % count)
    shutil.rmtree(folder, ignore_errors=True)
    os.makedirs(folder)
    for i in range(count):
        shutil.copy(os.path.join(frames, "%06d.png" % (i % 2)), os.path.join(folder, "%06d.png" % i))
    return folder


def main():
    binary, fixture, layer_dir, work = sys.argv[1:5]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    k = json.load(open(os.path.join(fixture, "fixture.json")))["intrinsics_raw"]
    common = ["--intrinsics", "%g,%g,%g,%g" % (k["fx"], k["fy"], k["cx"], k["cy"]), "--vo-weights",
              os.path.join(fixture, "vonet.safetensors"), "--init-mask", "none"]
    frames = os.path.join(fixture, "frames")
    check_no_device(binary, frames, common, layer_dir, work)
    check_out_of_memory(binary, frames, common, layer_dir, work)
    check_lost_device(binary, frames, common, layer_dir, work)
    if failures:
        print("%d check(s) failed" % len(failures))
        sys.exit(1)
    print("all fault checks passed")


def check_no_device(binary, frames, common, layer_dir, work):
    out = os.path.join(work, "no_device_out")
    no_driver = dict(layer_env(layer_dir), VK_ICD_FILENAMES=os.path.join(work, "no_such_driver.json"))
    # Mesa 22.3's implicit device-select layer crashes on an empty device list (it sits above the
    # test layer), so it is turned off where the test layer hides the devices.
    no_devices = dict(layer_env(layer_dir, NO_DEVICES=1), NODEVICE_SELECT="1")
    cases = (("no Vulkan driver", no_driver, "no Vulkan 1.1 implementation found"),
             ("a driver without devices", no_devices, "no Vulkan device found"))
    for name, env, needle in cases:
        code, log = run(binary, ["--images", frames, "--out", out] + common, env)
        check(code == 1 and log.startswith("dytanvo: " + needle) and "mesa-vulkan-drivers" in log
              and log.count("\n") == 1, "%s: one line saying so and what to install (exit %d): %s"
              % (name, code, log.strip()[:300]))
        check(not os.path.exists(out), "%s: no output folder" % name)


def check_out_of_memory(binary, frames, common, layer_dir, work):
    out = os.path.join(work, "oom_out")
    code, log = run(binary, ["--images", frames, "--out", out] + common, layer_env(layer_dir, HEAP_MIB=256))
    m = re.search(r"allocating ([\d.]+) MiB for buffer '([^']+)' with ([\d.]+) MiB already allocated, ([\d.]+) MiB in all "
                  r"\(the device's memory heap is 256\.0 MiB", log)
    check(code == 1 and m is not None and "VK_ERROR_OUT_OF_DEVICE_MEMORY" in log and log.count("\n") == 1,
          "out of device memory: one line naming the buffer, what it needs, what is held and the heap (exit %d): %s"
          % (code, log.strip()[:400]))
    if m:
        need, held, total = float(m.group(1)), float(m.group(3)), float(m.group(4))
        check(abs(need + held - total) <= 0.1 and total > 256, "the sizes add up past the heap: %.1f + %.1f = %.1f MiB"
              % (need, held, total))
    check(not os.path.exists(out), "out of device memory: nothing written, no output folder")


def check_lost_device(binary, frames, common, layer_dir, work):
    gt = os.path.join(work, "gt.txt")
    with open(gt, "w") as f:
        for i in range(6):
            f.write("%g %g 0 0 0 0 1\n" % (0.1 * i, 0.01 * i * i))
    # Fence waits per run: those of the start, then the same number per frame pair.
    waits = {}
    healthy = {}
    for count in (2, 6):
        log_file = os.path.join(work, "waits%d.log" % count)
        out = os.path.join(work, "healthy%d" % count)
        gt_args = ["--gt", gt] if count == 6 else []
        code, log = run(binary, ["--images", sequence(frames, work, count), "--out", out] + gt_args + common,
                        layer_env(layer_dir, LOG=log_file))
        check(code == 0, "a healthy %d-frame run under the layer exits 0: %s" % (count, log.strip()[:300]))
        events = read_log(log_file)
        waits[count] = sum(1 for e in events if e[0] == "wait")
        healthy[count] = out
        per_pair = None
        if count == 6:
            per_pair = (waits[6] - waits[2]) // 4
            first_pair_end = waits[2]
            late = [e for e in events if e[0] == "alloc" and e[2] >= first_pair_end]
            live = [e for e in events if e[0] == "device-destroyed"]
            check(per_pair > 0 and (waits[6] - waits[2]) % 4 == 0, "the same number of fence waits each pair (%d)"
                  % per_pair)
            check(not late, "no device memory allocated after the first frame pair (%d allocations after it)" % len(late))
            check(live and live[0][1] == 0, "all device memory freed at the end")
    start = waits[2] - per_pair
    lose_at = start + 3 * per_pair + 1  # the first wait of the fourth pair
    out = os.path.join(work, "lost_out")
    code, log = run(binary, ["--images", sequence(frames, work, 6), "--out", out, "--gt", gt] + common,
                    layer_env(layer_dir, LOSE_AT_WAIT=lose_at))
    check(code == 1 and "VK_ERROR_DEVICE_LOST" in log and "stopped at the pair of frames 3 and 4" in log
          and "the 3 motions computed before it are in" in log,
          "a lost device: exit 1 naming VK_ERROR_DEVICE_LOST and the pair (exit %d): %s" % (code, log.strip()[:400]))
    motions = os.path.join(out, "motions.txt")
    kept = open(motions).read().splitlines() if os.path.exists(motions) else []
    want = open(os.path.join(healthy[6], "motions.txt")).read().splitlines()[:3]
    check(kept == want, "a lost device: the 3 motions before it kept, equal to the healthy run's (%d kept)" % len(kept))
    for written in ("trajectory.txt", "trajectory_tum.txt", "trajectory_kitti.txt"):
        path = os.path.join(out, written)
        check(os.path.exists(path) and open(path).read().count("\n") == 4, "a lost device: %s holds 4 poses" % written)
    check(os.path.exists(os.path.join(out, "metrics.json")), "a lost device: metrics of the 3 pairs done")


if __name__ == "__main__":
    main()
