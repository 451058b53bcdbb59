#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: sets up (scripts/setup.sh), writes random-weight
# stand-ins for the four released checkpoints, and runs the full DytanVO loop (matching, VCN and
# MiDaS once per pair, then pose -> segmentation -> pose, 2 passes) on the first frames of
# OpenCV's vtest.avi (from Debian's opencv-doc), saving motions, trajectory, flow and the masks
# with their overlays. With random weights the motion and masks are meaningless: this shows the
# pipeline working and its speed. The frames are resized from 768x576 to 640x480 first: the
# segmentation network's finest 4-D cost volume must fit one buffer binding (128 MiB on lavapipe),
# which holds segmentation inputs up to 576x768, i.e. raw frames up to 640x480.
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
w="$out/weights"
[ -f "$w/midas_v21_384.pt" ] || /usr/bin/python3 scripts/make_random_weights.py "$w"
build/bin/weights_tool verify "$w/flownet.pkl" --model pwc
build/bin/weights_tool verify "$w/posenet.pkl" --model pose
build/bin/weights_tool verify "$w/segnet-sf.pth" --model segnet
build/bin/weights_tool verify "$w/midas_v21_384.pt" --model midas
frames="$out/frames"
rm -rf "$frames" && mkdir -p "$frames"
/usr/bin/python3 - "$video" "$frames" "${DEMO_FRAMES:-4}" <<'PY'
import sys, cv2
video, folder, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
cap = cv2.VideoCapture(video)
for i in range(count):
    ok, frame = cap.read()
    if not ok:
        break
    cv2.imwrite("%s/%06d.png" % (folder, i), cv2.resize(frame, (640, 480), interpolation=cv2.INTER_AREA))
PY
build/bin/dytanvo run --images "$frames" --intrinsics 500,500,320,240 \
  --flow-weights "$w/flownet.pkl" --pose-weights "$w/posenet.pkl" \
  --seg-weights "$w/segnet-sf.pth" --midas-weights "$w/midas_v21_384.pt" --iterations 2 \
  --seed 1 --out "$out/run" --save-flow --save-mask --profile --verbose
echo
echo "motions (tx ty tz rx ry rz per frame pair; random weights, so meaningless):"
cat "$out/run/motions.txt"
echo "outputs in $out/run: motions.txt trajectory.txt trajectory_tum.txt flow/ mask/ (the masks and their"
echo "overlays: mask/NNNNNN_overlay.png, the frame with the pixels the segmentation masked tinted red)"
