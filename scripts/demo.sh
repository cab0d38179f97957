#!/usr/bin/env bash
# `make demo`: the main job end to end on CPU, then where its results and TensorBoard logs are.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
OUT=outputs/demo
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# The demo's networks are small: one thread is fastest, and on a busy CPU far faster than two.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"

# The scaffolded example plugin: a sweep over seeds and widths, then its table.
if [ ! -d build/demo/example ]; then
    "$BIN/robossl" new-plugin example --dir build/demo
fi
"$BIN/python" -m pip install --quiet --no-deps --no-build-isolation -e build/demo/example
"$BIN/robossl" -m experiment=example/quick seed=0,1 model.hidden=16,64 paths.output_root="$OUT"

sweep=$(ls -d "$OUT"/multirun/* | tail -n 1)
echo
"$BIN/robossl" report "$sweep"
echo

# Chapter 4: the shipped GGIK Panda model solving 200 held-out IK problems (no training).
ggik="$OUT/ggik_shipped"
"$BIN/robossl" experiment=ggik/shipped hydra.run.dir="$ggik"
echo
cat "$ggik/accuracy/accuracy.md"
echo
echo "Results:     $sweep/<job>/metrics.json, results.md, <evaluator>/"
echo "             $ggik/metrics.json, accuracy/, joint_limits/"
echo "TensorBoard: $BIN/tensorboard --logdir $OUT"
