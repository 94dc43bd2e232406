#!/usr/bin/env bash
# Render a run folder with ParaView, without a display:
#   paraview/render.sh RUN_FOLDER [OUT_DIR]
# starts a virtual X server of its own and waits until it accepts clients (Xvfb
# -displayfd writes its display number only then; xvfb-run -a raced a server still
# shutting down, and a socket file can exist before the server answers), runs
# pvbatch paraview/render_run.py, and stops the server.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
fifo="$(mktemp -u)"
mkfifo "$fifo"
Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp 3>"$fifo" >/dev/null 2>&1 &
server=$!
trap 'kill $server 2>/dev/null && wait $server 2>/dev/null; rm -f "$fifo"' EXIT  # wait: a dying server unlinks its socket path, which a new one may hold
if ! read -r -t 120 n <"$fifo"; then
    echo "render.sh: Xvfb did not start within 120 s" >&2
    exit 1
fi
# pvbatch's first X connection still fails now and then on a loaded machine ("bad X server
# connection", 2 of 8 calls while a benchmark ran): up to 3 tries, each one reported
for try in 1 2 3; do
    log="$(mktemp)"
    if DISPLAY=":$n" pvbatch "$here/render_run.py" "$@" >"$log" 2>&1; then
        cat "$log"; rm -f "$log"; exit 0
    fi
    if ! grep -q "bad X server connection" "$log" || [ "$try" = 3 ]; then
        cat "$log" >&2; rm -f "$log"; exit 1
    fi
    echo "render.sh: pvbatch could not connect to the X server (try $try of 3): again" >&2
    rm -f "$log"
    sleep 1
done
