#!/usr/bin/env bash
# On the GPU machine (after .device/c2/recv.sh): simulator and collection benchmarks into $OUT.
set -euo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
python scripts/bench_sim.py --device cuda --nworld 1024 4096 16384 --out "$OUT/bench.jsonl"
python scripts/bench_env.py --device cuda --num-envs 4096 16384 --out "$OUT/bench.jsonl"
python scripts/bench_train.py --device cuda --num-envs 4096 16384 --iterations 20 --out "$OUT/bench.jsonl"
# Planner training: graph-captured or not (the row's cuda_graphs says), and how fast.
python scripts/bench_train.py --stage planner --controller assets/checkpoints/controller/policy.pt --device cuda \
  --num-envs 4096 --iterations 10 --out "$OUT/bench.jsonl"
save_warp_cache
