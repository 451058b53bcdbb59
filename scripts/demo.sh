#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: sets up (scripts/setup.sh), writes random-weight
# stand-ins for the released checkpoints, and runs `dytanvo run` on the first frames of
# OpenCV's vtest.avi (from Debian's opencv-doc), saving motions, trajectory and flow.
# With random weights the motion is meaningless: this shows the pipeline working and its speed.
# DEMO_FRAMES (default 4) sets how many frames are processed.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
video=/usr/share/doc/opencv-doc/examples/data/vtest.avi
if [ ! -f "$video" ]; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends opencv-doc
fi
out=build/demo
[ -f "$out/weights/posenet.pkl" ] || /usr/bin/python3 scripts/make_random_weights.py "$out/weights"
build/bin/weights_tool verify "$out/weights/flownet.pkl" --model pwc
build/bin/weights_tool verify "$out/weights/posenet.pkl" --model pose
build/bin/dytanvo run --images "$video" --max-frames "${DEMO_FRAMES:-4}" --intrinsics 600,600,384,288 \
  --flow-weights "$out/weights/flownet.pkl" --pose-weights "$out/weights/posenet.pkl" \
  --iterations 1 --seed 1 --out "$out/run" --save-flow --save-mask --profile --verbose
echo
echo "motions (tx ty tz rx ry rz per frame pair; random weights, so meaningless):"
cat "$out/run/motions.txt"
echo "outputs in $out/run: motions.txt trajectory.txt trajectory_tum.txt flow/ mask/"
