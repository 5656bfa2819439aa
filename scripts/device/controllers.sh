#!/usr/bin/env bash
# On the GPU machine (after .device/c2/recv.sh): the per-axis Controller runs of issue 12, side by side
# on one GPU, each within MINUTES of wall time and resumable (runs.sh: /tmp/runs/NAME while the machine
# stays warm, else the light checkpoint carried in under .device/resume/NAME/model_light.pt, which is
# the committed assets/checkpoints/NAME/model_light.pt of the last session). Then, with EVAL=1, the
# per-axis Table II of each final policy on the nominal simulator (helom.eval, domain randomization off)
# into $OUT/eval_NAME.json. Each run's archive carries its ledger line (ledger_entry.json).
#   MINUTES=7 EVAL=1 bash scripts/device/controllers.sh
#
# The variants differ only in the paper-silent reward sigmas; both sample commands the same way (our
# choices, see docs/CONTROLLER_TRAINING.md): v_y in [-0.45, 0.45] (Table II evaluates
# [-0.4, 0.4]), 30 % single-axis draws (only one of v_x, v_y, w_z non-zero), 10 % standing draws, a
# command held 5 s (the Planner changes commands every step; 10 s held left few transitions).
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
COMMON="--num-envs ${NUM_ENVS:-4096} --iterations 100000 --seed ${SEED:-1} --snapshots"
COMMON+=" --env commands.vy_range=[-0.45,0.45] --env commands.single_axis_prob=0.3"
COMMON+=" --env commands.stand_prob=0.1 --env commands.resample_steps=250"
runs=()  # VARIANTS: which to train (both by default)
for v in ${VARIANTS:-ctrl_axes ctrl_axes_tight}; do
  case $v in
    ctrl_axes) runs+=(ctrl_axes "$COMMON --env rewards.sigma_xy=0.05 --env rewards.sigma_z=0.1 --env rewards.sigma_p=0.002") ;;
    ctrl_axes_tight) runs+=(ctrl_axes_tight "$COMMON --env rewards.sigma_xy=0.02 --env rewards.sigma_z=0.05 --env rewards.sigma_p=0.001") ;;
    *) echo "VARIANTS: unknown variant $v (ctrl_axes, ctrl_axes_tight)"; exit 2 ;;
  esac
done
SNAP_EVERY=${SNAP_EVERY:-250} bash scripts/device/runs.sh "${runs[@]}"
if [ -n "${EVAL:-}" ]; then
  for ((i = 0; i < ${#runs[@]}; i += 2)); do
    name=${runs[i]}
    [ -f "${RUNS_ROOT:-/tmp/runs}/$name/export/policy.pt" ] || continue
    timeout "${EVAL_S:-150}" python scripts/eval_tracking.py --policy "${RUNS_ROOT:-/tmp/runs}/$name/export/policy.pt" \
      --device "${DEVICE:-cuda}" --num-envs "${EVAL_ENVS:-1020}" --seconds "${EVAL_SECONDS:-20}" --no-domain-rand \
      --out "$OUT/eval_$name.json" 2>&1 | grep -v "Warp CUDA warning"
    cp "$OUT/eval_$name.json" "${RUNS_ROOT:-/tmp/runs}/eval_tracking_$name.json" 2>/dev/null  # planners.sh picks by it
  done
fi
[ -n "${CACHE:-}" ] && save_warp_cache
ls -la "$OUT"
