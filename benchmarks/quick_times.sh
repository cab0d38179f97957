#!/usr/bin/env bash
# The README's times of the four quick experiments, measured: for each, wall and CPU time
# (user + sys of the whole process tree, from /usr/bin/time) and the machine's 1-minute load
# average before and after, since wall time on a shared machine depends on the load.
#   bash benchmarks/quick_times.sh [ssm ggik pvp photobot]   (default: all four, in turn)
# Each run's outputs go to outputs/quick_times/<chapter>/ (results.md, TensorBoard logs).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=outputs/quick_times
mkdir -p "$OUT"
chapters=("${@:-ssm ggik pvp photobot}")
# shellcheck disable=SC2206
chapters=(${chapters[*]})
printf "%-9s %9s %9s %12s %12s %s\n" chapter wall_s cpu_s load_before load_after status
for chapter in "${chapters[@]}"; do
    before=$(cut -d' ' -f1 /proc/loadavg)
    rm -rf "$OUT/$chapter"
    set +e
    /usr/bin/time -f "%e %U %S" -o "$OUT/$chapter.time" \
        .venv/bin/robossl "experiment=$chapter/quick" "hydra.run.dir=$OUT/$chapter" \
        > "$OUT/$chapter.log" 2>&1
    status=$?
    set -e
    after=$(cut -d' ' -f1 /proc/loadavg)
    read -r wall user sys < <(tail -n 1 "$OUT/$chapter.time")
    cpu=$(awk -v u="$user" -v s="$sys" 'BEGIN { printf "%.0f", u + s }')
    printf "%-9s %9.0f %9s %12s %12s %s\n" "$chapter" "$wall" "$cpu" "$before" "$after" \
        "$([ "$status" -eq 0 ] && echo ok || echo "failed ($status): $OUT/$chapter.log")"
done
