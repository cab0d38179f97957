#!/usr/bin/env bash
# Issue 22's table: each planner on the same trained velocity reacher, the same six clean
# trials and seeds, then one table (mpc_planner_table.py). The oracle rows roll every plan on the
# true simulator (robossl_ssm/oracle_planning.py): diagnostics, never the method's result. The
# latent-cost oracle renders every predicted frame (13 ms each here), so it and its matched
# model row draw 16 plans x 3 refits; the others keep the evaluator's sizes.
# Overrides after OUT_DIR go to every row: the model settings the checkpoint was trained with
# (e.g. model.action_metric_weight=10) and ROWS=... picks rows (default: all six).
#   bash plugins/ssm/scripts/mpc_planner_table.sh CHECKPOINT OUT_DIR [OVERRIDE ...]
set -euo pipefail
usage="usage: [ROWS='qp cem ...'] mpc_planner_table.sh CHECKPOINT OUT_DIR [OVERRIDE ...]"
ckpt=${1:?$usage}
out=${2:?$usage}
shift 2
extra=("$@")
rows=${ROWS:-qp qp_line_search cem cem_small oracle_dynamics oracle_joint}
here=$(dirname "$0")
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 MUJOCO_GL=${MUJOCO_GL:-egl}
common=(experiment=ssm/reacher_velocity trainer=cpu fit=false "ckpt=$ckpt" 'evaluators=[ssm_mpc]'
  dataset.num_episodes=512 dataset.num_workers=0 model.window=8
  'evaluators.ssm.mpc.settings=[[0,0]]' evaluators.ssm.mpc.alternate=null
  evaluators.ssm.mpc.trials=6 evaluators.ssm.mpc.repeats=1
  'evaluators.ssm.mpc.weightings=[heteroscedastic]')
row() {
  local name=$1; shift
  [[ " $rows " == *" $name "* ]] || return 0
  [ -f "$out/$name/ssm.mpc/episodes.csv" ] && return  # finished before: resumable by row
  nice -n 10 robossl "${common[@]}" "${extra[@]}" "$@" "hydra.run.dir=$out/$name"
}
row qp evaluators.ssm.mpc.planner=qp
row qp_line_search evaluators.ssm.mpc.planner=qp evaluators.ssm.mpc.line_search=true
row cem evaluators.ssm.mpc.planner=cem
row cem_small evaluators.ssm.mpc.planner=cem evaluators.ssm.mpc.cem_samples=16 evaluators.ssm.mpc.max_iters=3
row oracle_dynamics evaluators.ssm.mpc.planner=oracle_dynamics evaluators.ssm.mpc.cem_samples=16 evaluators.ssm.mpc.max_iters=3
row oracle_joint evaluators.ssm.mpc.planner=oracle_joint evaluators.ssm.mpc.cem_samples=64
runs=()
for name in $rows; do runs+=("$out/$name"); done
python "$here/mpc_planner_table.py" "${runs[@]}"
