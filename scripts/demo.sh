#!/usr/bin/env bash
# `make demo`: the main job end to end on CPU, then where its results and TensorBoard logs are.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
OUT=outputs/demo
export MUJOCO_GL="${MUJOCO_GL:-egl}"
LOG="$OUT/demo.log"
mkdir -p "$OUT"
# A step's own output goes to $LOG; it is shown only when the step fails.
quiet() { "$@" > "$LOG" 2>&1 || { cat "$LOG"; exit 1; }; }

# The scaffolded example plugin: a sweep over seeds and widths, then its table.
if [ ! -d build/demo/example ]; then
    "$BIN/robossl" new-plugin example --dir build/demo > /dev/null
fi
quiet "$BIN/python" -m pip install --quiet --no-deps --no-build-isolation -e build/demo/example
echo "== 1. The example plugin (robossl new-plugin example): a sweep of 2 seeds x 2 widths"
quiet "$BIN/robossl" -m experiment=example/quick seed=0,1 model.hidden=16,64 paths.output_root="$OUT"
sweep=$(ls -d "$OUT"/multirun/* | tail -n 1)
echo "   robossl report $sweep: test-set MSE and R^2 of the regressor, mean ± std over seeds"
echo
"$BIN/robossl" report "$sweep" --metric eval val/loss
echo

# Chapter 4: the shipped GGIK Panda model on 200 held-out IK problems (no training).
ggik="$OUT/ggik_shipped"
echo "== 2. Chapter 4: the shipped GGIK Panda model sampling IK solutions for 200 held-out goals"
quiet "$BIN/robossl" experiment=ggik/shipped hydra.run.dir="$ggik"
echo "   Errors of GGIK's own samples (no local solver), beside uniformly random configurations."
echo "   The CPU-trained model lands hundreds of mm closer than random but not within 1 mm, so"
echo "   success_rate (best sample within 1 mm and 1 deg) is 0 for both. Seeded by these samples"
echo "   the local solver solves every goal of 1000, as it does from random seeds (plugins/ggik/docs/results.md)."
echo
cat "$ggik/ggik.accuracy/accuracy.md"
echo
echo "Results:     $sweep/<job>/metrics.json, results.md, <evaluator>/"
echo "             $ggik/metrics.json, ggik.accuracy/, ggik.joint_limits/"
echo "TensorBoard: $BIN/tensorboard --logdir $OUT"
