#!/usr/bin/env bash
# On the GPU machine: train (or continue) the controller within a wall-time budget, keep the run under
# /tmp/runs (survives between calls while the machine stays warm) and copy the newest results to $OUT.
#   MINUTES=7 ITERS=3000 NUM_ENVS=4096 bash scripts/device/train_controller.sh
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
RUN=/tmp/runs/controller; mkdir -p "$RUN"
RESUME=""
last=$(ls -t "$RUN"/model_*.pt 2>/dev/null | head -1)
[ -n "$last" ] && RESUME="--resume $last"
python scripts/train.py --device cuda --num-envs "${NUM_ENVS:-4096}" --iterations "${ITERS:-3000}" \
  --max-minutes "${MINUTES:-7}" --save-interval "${CHUNK:-50}" --seed "${SEED:-1}" --log-dir "$RUN" --no-progress $RESUME \
  2>&1 | tee -a "$RUN/train.log" | grep -v "^\s*$" | tail -40
last=$(ls -t "$RUN"/model_*.pt | head -1)
mkdir -p "$OUT/export"
python scripts/device/light_checkpoint.py "$last" "$OUT/model_light.pt"  # under the 16 MB return limit
cp "${last%.pt}.json" "$OUT/model.json"
cp "$RUN/training_curves.png" "$RUN/train.log" "$OUT/"
cp "$RUN/export/policy.pt" "$RUN/export/policy.json" "$OUT/export/"
save_warp_cache
ls -la "$OUT" "$OUT/export"
