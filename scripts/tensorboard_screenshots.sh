#!/usr/bin/env bash
# Screenshots of TensorBoard's tabs over the runs under LOGDIR, from Debian's chromium in
# headless mode, into OUT (docs/tensorboard/ by default): what a reader sees of a run.
#   bash scripts/tensorboard_screenshots.sh outputs/quick_times [docs/tensorboard]
# Needs `apt-get install chromium` (Debian's package); TensorBoard is the venv's.
set -euo pipefail
cd "$(dirname "$0")/.."
LOGDIR=${1:?usage: $0 LOGDIR [OUT]}
OUT=${2:-docs/tensorboard}
PORT=${PORT:-6123}
BROWSER=$(command -v chromium || command -v chromium-browser || true)
[ -n "$BROWSER" ] || { echo "no chromium: apt-get install chromium" >&2; exit 1; }
mkdir -p "$OUT"
.venv/bin/tensorboard --logdir "$LOGDIR" --port "$PORT" --bind_all > /tmp/tensorboard-screens.log 2>&1 &
board=$!
trap 'kill "$board" 2>/dev/null || true' EXIT
for _ in $(seq 60); do
    curl -sf "http://localhost:$PORT/data/runs" > /dev/null && break
    sleep 1
done
for _ in $(seq 120); do  # until it has read the event files: a dashboard is enabled
    curl -sf "http://localhost:$PORT/data/plugins_listing" | grep -q '"enabled": *true' && break
    sleep 1
done
sleep 3
for tab in timeseries scalars images text hparams; do
    "$BROWSER" --headless=new --no-sandbox --disable-gpu --hide-scrollbars \
        --window-size=1600,1000 --virtual-time-budget=20000 \
        --screenshot="$OUT/$tab.png" "http://localhost:$PORT/#$tab" > /dev/null 2>&1
    echo "$OUT/$tab.png"
done
