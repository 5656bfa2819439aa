#!/usr/bin/env bash
# On the GPU machine (after .device/c2/recv.sh): the Controller trained side by side with the paper-silent
# reward sigmas at our defaults and at tighter ones (A/B, same seed and budget), policy snapshots for the
# time-to-target curve, then Table II tracking of both final policies on the GPU (planners.sh picks the
# better one from these); plus a short CUDA smoke run of the planner stage (training + evaluation) on the
# committed controller. Small outputs come back in $OUT/misc.tar.gz.
#   MINUTES=7 bash scripts/device/controllers.sh
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
P0=assets/checkpoints/controller/policy.pt
rm -rf /tmp/misc; mkdir -p /tmp/misc
if [ -n "${BENCH:-}" ]; then  # alone on the GPU, before the runs (its mujoco_warp compile is theirs too)
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee /tmp/misc/gpu.txt
  python scripts/bench_sim.py --device "${DEVICE:-cuda}" --nworld 1024 4096 16384 --out /tmp/misc/bench.jsonl 2>&1 | tail -4
fi
(python scripts/train.py --stage planner --device "${DEVICE:-cuda}" --controller $P0 --num-envs "${SMOKE_ENVS:-512}" --iterations 4 \
   --save-interval 2 --log-dir /tmp/psmoke --no-progress >/tmp/misc/psmoke.log 2>&1 &&
 timeout 120 python scripts/eval_push.py --policy /tmp/psmoke/export --controller $P0 --episodes "${SMOKE_ENVS:-256}" \
   --episode-seconds 5 --device "${DEVICE:-cuda}" --out /tmp/misc/psmoke_eval.json >>/tmp/misc/psmoke.log 2>&1) &
common="--num-envs ${NUM_ENVS:-4096} --iterations 100000 --seed ${SEED:-1} --snapshots"
tight="--env rewards.sigma_xy=0.05 --env rewards.sigma_z=0.1 --env rewards.sigma_p=0.002"
echo "$tight" >/tmp/runs_tight_args
runs=()  # VARIANTS: which of the two to train (both by default)
for v in ${VARIANTS:-default tight}; do
  case $v in
    default) runs+=(controller "$common") ;;
    tight) runs+=(controller_tight "$common $tight") ;;
    *) echo "VARIANTS: unknown variant $v (default, tight)"; exit 2 ;;
  esac
done
SNAP_EVERY=${SNAP_EVERY:-250} bash scripts/device/runs.sh "${runs[@]}"
wait
for name in controller controller_tight; do
  [ -f /tmp/runs/$name/export/policy.pt ] || continue
  timeout "${EVAL_S:-70}" python scripts/eval_tracking.py --policy /tmp/runs/$name/export/policy.pt --device "${DEVICE:-cuda}" \
    --num-envs "${EVAL_ENVS:-256}" --seconds "${EVAL_SECONDS:-20}" --out /tmp/misc/eval_tracking_$name.json 2>&1 | tail -9
done
cp /tmp/misc/eval_tracking_*.json /tmp/runs/ 2>/dev/null  # for planners.sh to pick the better one
tar -czf "$OUT/misc.tar.gz" -C /tmp misc
save_warp_cache
ls -la "$OUT"
