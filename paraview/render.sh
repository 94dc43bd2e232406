#!/usr/bin/env bash
# Render a run folder with ParaView, without a display:
#   paraview/render.sh RUN_FOLDER [OUT_DIR]
# starts a virtual X server of its own (Xvfb; xvfb-run -a can race a server that is
# still shutting down), runs pvbatch paraview/render_run.py, and stops the server.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
n=$(( 200 + $$ % 700 ))
while [ -e "/tmp/.X11-unix/X$n" ] || [ -e "/tmp/.X$n-lock" ]; do n=$((n + 1)); done
Xvfb ":$n" -screen 0 1280x1024x24 -nolisten tcp >/dev/null 2>&1 &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 100); do [ -S "/tmp/.X11-unix/X$n" ] && break; sleep 0.1; done
DISPLAY=":$n" pvbatch "$here/render_run.py" "$@"
