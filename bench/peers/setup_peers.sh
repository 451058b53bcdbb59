#!/usr/bin/env bash
# Creates build/peers-venv for the dytanvo-bench peers (ONNX Runtime, ncnn + pnnx) on top of
# Debian's Python, whose torch (python3-torch) stays visible through --system-site-packages.
# Idempotent: a venv that already has the pinned versions is left as it is.
# Prints the interpreter to use as its last line of stdout.
#   PEERS_VENV=DIR  where to put the venv (default: <repo>/build/peers-venv)
#   PEERS_PYTHON=PY the base interpreter (default: /usr/bin/python3)
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
venv=${PEERS_VENV:-$repo/build/peers-venv}
base=${PEERS_PYTHON:-/usr/bin/python3}
# The versions measured with; ncnn and pnnx are date-versioned and released together.
pins=(onnxruntime==1.32.0 ncnn==1.0.20261020 pnnx==20261020)

log() { echo "setup_peers: $*" >&2; }

if ! "$base" -c 'import torch' 2>/dev/null; then
  log "$base cannot import torch; on Debian: apt-get install -y python3-torch"
  exit 1
fi
if [ ! -x "$venv/bin/python" ]; then
  if ! "$base" -c 'import ensurepip, venv' 2>/dev/null; then
    log "$base lacks venv/ensurepip; on Debian: apt-get install -y python3-venv"
    exit 1
  fi
  log "creating $venv"
  "$base" -m venv --system-site-packages "$venv"
fi

want=$(printf '%s\n' "${pins[@]}")
have=$("$venv/bin/python" - "${pins[@]}" <<'EOF' 2>/dev/null || true
import sys
from importlib.metadata import version, PackageNotFoundError
for pin in sys.argv[1:]:
    name = pin.split("==")[0]
    try:
        print("%s==%s" % (name, version(name)))
    except PackageNotFoundError:
        pass
EOF
)
if [ "$have" != "$want" ]; then
  log "installing ${pins[*]}"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q "${pins[@]}" >&2
fi
"$venv/bin/python" -c 'import torch, onnxruntime, ncnn, pnnx' >&2 || {
  log "the venv at $venv cannot import its packages"; exit 1; }
echo "$venv/bin/python"
