"""The installed package works for another project: `cmake --install` of this build into a
prefix, examples/track_frames configured with find_package(DytanVO) against that prefix only,
built, and run on the n448 fixture frames must print the command's motions.txt exactly; the
installed library exports the public API only; `cpack` makes a .deb holding the same files.

Usage: check_package.py BUILD_DIR SOURCE_DIR DYTANVO_BINARY FIXTURE_DIR WORK_DIR"""
import glob
import json
import os
import shutil
import subprocess
import sys

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def sh(args, **kw):
    p = subprocess.run(args, capture_output=True, text=True, **kw)
    return p.returncode, p.stdout + p.stderr


def main():
    build, source, binary, fixture, work = sys.argv[1:6]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    prefix = os.path.join(work, "prefix")
    code, log = sh(["cmake", "--install", build, "--prefix", prefix])
    check(code == 0, "cmake --install into a fresh prefix\n" + log[-2000:])
    installed = {os.path.relpath(p, prefix) for p in glob.glob(prefix + "/**", recursive=True) if os.path.isfile(p)}
    for want in ("include/dytanvo/dytanvo.h", "include/dytanvo/vulkan.h", "lib/cmake/DytanVO/DytanVOConfig.cmake",
                 "lib/cmake/DytanVO/DytanVOConfigVersion.cmake", "lib/cmake/DytanVO/DytanVOTargets.cmake",
                 "bin/dytanvo", "bin/weights_tool"):
        check(want in installed, "installed: " + want)
    libs = [p for p in installed if os.path.basename(p).startswith("libdytanvo.so")]
    check(libs, "installed: libdytanvo.so (%s)" % libs)
    internal = [p for p in installed if p.startswith("include/") and p not in ("include/dytanvo/dytanvo.h",
                                                                               "include/dytanvo/vulkan.h")]
    check(not internal, "no internal header installed: %s" % internal)

    # The library exports the public API and nothing of the internals it links statically.
    code, symbols = sh(["nm", "-DC", "--defined-only", os.path.join(prefix, "lib", "libdytanvo.so")])
    exported = [l.split(" ", 2)[2] for l in symbols.splitlines() if l.split(" ")[1:2] and l.split(" ")[1] in "TDB"]
    leaked = [s for s in exported if s.startswith("dytanvo::") and not (
        s.startswith("dytanvo::Tracker::") or s.split("(")[0] in
        ("dytanvo::preset_intrinsics", "dytanvo::kitti_intrinsics", "dytanvo::ned_to_camera",
                              "dytanvo::device_flow", "dytanvo::device_mask"))]
    check(code == 0 and any("dytanvo::Tracker::track" in s for s in exported),
          "libdytanvo.so exports dytanvo::Tracker::track")
    check(not leaked, "libdytanvo.so exports no internal dytanvo:: symbol: %s" % leaked[:5])

    example = os.path.join(work, "example")
    code, log = sh(["cmake", "-S", os.path.join(source, "examples", "track_frames"), "-B", example,
                    "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_PREFIX_PATH=" + prefix])
    check(code == 0, "the example configures with find_package(DytanVO) from the prefix\n" + log[-3000:])
    code, log = sh(["cmake", "--build", example, "-j2"])
    check(code == 0, "the example builds against the installed package\n" + log[-3000:])
    exe = os.path.join(example, "track_frames")
    code, ldd = sh(["ldd", exe])
    check(os.path.join(prefix, "lib", "libdytanvo.so") in ldd, "the example loads the installed libdytanvo.so\n" + ldd)

    meta = json.load(open(os.path.join(fixture, "fixture.json")))
    k = meta["intrinsics_raw"]
    intr = "%g,%g,%g,%g" % (k["fx"], k["fy"], k["cx"], k["cy"])
    frames = sorted(glob.glob(os.path.join(fixture, "frames", "*.png")))
    weights = os.path.join(fixture, "vonet.safetensors")
    env = dict(os.environ, DYTANVO_VALIDATION="1")
    p = subprocess.run([exe, weights, intr] + frames, capture_output=True, text=True, env=env)
    check(p.returncode == 0 and "[vulkan validation]" not in p.stderr,
          "the example tracks the fixture frames (exit %d)\n%s" % (p.returncode, p.stderr[-2000:]))
    out = os.path.join(work, "command")
    q = subprocess.run([binary, "run", "--quiet", "--images", os.path.join(fixture, "frames"), "--intrinsics", intr,
                        "--vo-weights", weights, "--out", out], capture_output=True, text=True, env=env)
    check(q.returncode == 0, "the command runs the same frames\n" + q.stderr[-2000:])
    if q.returncode == 0:
        want = open(os.path.join(out, "motions.txt")).read()
        check(p.stdout == want and want.count("\n") == len(frames) - 1,
              "the example's motions equal the command's motions.txt:\n%s\n%s" % (p.stdout, want))
    p = subprocess.run([exe, os.path.join(work, "missing.safetensors"), intr] + frames, capture_output=True, text=True)
    check(p.returncode == 1 and "missing.safetensors" in p.stderr,
          "a missing checkpoint reaches the application as a dytanvo::Error naming the file: " + p.stderr.strip()[:200])

    code, log = sh(["cpack", "-G", "DEB", "-B", os.path.join(work, "deb")], cwd=build)
    debs = glob.glob(os.path.join(work, "deb", "*.deb"))
    check(code == 0 and len(debs) == 1, "cpack -G DEB makes one .deb\n" + log[-2000:])
    if debs:
        code, listing = sh(["dpkg-deb", "-c", debs[0]])
        for want in ("./usr/include/dytanvo/dytanvo.h", "./usr/bin/dytanvo", "DytanVOConfig.cmake", "libdytanvo.so"):
            check(want in listing, ".deb holds " + want)
        code, info = sh(["dpkg-deb", "-I", debs[0]])
        depends = [l for l in info.splitlines() if l.strip().startswith("Depends:")]
        check(depends and "libvulkan1" in depends[0], ".deb depends on libvulkan1: %s" % depends)

    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
