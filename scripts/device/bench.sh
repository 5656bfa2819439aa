#!/usr/bin/env bash
# On the GPU machine (after the last chunk's recv.sh, see scripts/device/stage.sh): simulator, collection
# and training benchmarks into $OUT/bench.jsonl. ONLY=train skips the simulator and collection rows
# (measured on 2026-12-13). With .device/before.tar.gz carried in (scripts/device/stage_before.sh: the
# tree before issue 13's change), the same training rows of that tree go to $OUT/bench_before.jsonl in
# the same call: the before/after comparison issue 13 asks for.
set -euo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
if [ "${ONLY:-all}" != train ]; then
  python scripts/bench_sim.py --device cuda --nworld 1024 4096 16384 --out "$OUT/bench.jsonl"
  python scripts/bench_env.py --device cuda --num-envs 4096 16384 --out "$OUT/bench.jsonl"
fi
train_rows() {  # $1: jsonl; run in the tree to measure, with that tree's committed controller frozen
  local ctrl=$PWD/assets/checkpoints/controller/policy.pt
  timeout "${ROW_S:-150}" python scripts/bench_train.py --device cuda --num-envs 4096 16384 --iterations 20 \
    --out "$1" || echo "controller rows: exit $?"
  # Planner training: graph-captured or not (the row's cuda_graphs says), and how fast.
  timeout "${ROW_S:-150}" python scripts/bench_train.py --stage planner --controller "$ctrl" --device cuda \
    --num-envs 4096 8192 16384 --iterations 10 --out "$1" || echo "planner rows: exit $?"
}
train_rows "$OUT/bench.jsonl"
if [ -f .device/before.tar.gz ]; then
  rm -rf /tmp/before && mkdir -p /tmp/before && tar -xzf .device/before.tar.gz -C /tmp/before
  echo "before: $(cat .device/before.rev 2>/dev/null || echo '?')"
  (cd /tmp/before && PYTHONPATH=/tmp/before train_rows "$OUT/bench_before.jsonl")
fi
save_warp_cache
