#!/usr/bin/env bash
# On the GPU machine: train (or continue) the controller within a wall-time budget, keep the run under
# /tmp/runs (survives between calls while the machine stays warm) and copy the newest results to $OUT.
#   MINUTES=7 ITERS=3000 NUM_ENVS=4096 bash scripts/device/train_controller.sh
set -uo pipefail
export PYTHONUNBUFFERED=1 PYTHONPATH=$PWD:${PYTHONPATH:-}
RUN=/tmp/runs/controller; mkdir -p "$RUN"
RESUME=""
last=$(ls -t "$RUN"/model_*.pt 2>/dev/null | head -1)
[ -n "$last" ] && RESUME="--resume $last"
python scripts/train.py --device cuda --num-envs "${NUM_ENVS:-4096}" --iterations "${ITERS:-3000}" \
  --max-minutes "${MINUTES:-7}" --save-interval "${CHUNK:-50}" --seed "${SEED:-1}" --log-dir "$RUN" --no-progress $RESUME \
  2>&1 | tee -a "$RUN/train.log" | grep -v "^\s*$" | tail -40
last=$(ls -t "$RUN"/model_*.pt | head -1)
mkdir -p "$OUT/export"
# The full checkpoint carries every world's simulator state and observation history (36 MB at 4096
# worlds: over the 16 MB a file may bring back). Bring back a light one: networks, optimizers,
# normalizers, iteration, RNG; `--resume` from it continues training but not bit-exactly.
python - "$last" "$OUT/model_light.pt" <<'PY'
import sys, torch
ckpt = torch.load(sys.argv[1], map_location="cpu", weights_only=False)
ckpt["env"], ckpt["obs_history"] = None, None
torch.save(ckpt, sys.argv[2])
PY
cp "${last%.pt}.json" "$OUT/model.json"
cp "$RUN/training_curves.png" "$RUN/train.log" "$OUT/"
cp "$RUN/export/policy.pt" "$RUN/export/policy.json" "$OUT/export/"
ls -la "$OUT" "$OUT/export"
