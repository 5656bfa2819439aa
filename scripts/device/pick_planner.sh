#!/usr/bin/env bash
# On the GPU machine, after `SNAPSHOTS=1 ... planners.sh` trained RUN (the same call, or a later one on
# the warm machine): picks the policy to report on validation episodes, then measures Table I on it.
#   1. candidates: the committed export (what this machine's training continued from, at its ledger's
#      last iteration), every STRIDE-th snapshot after it and the last snapshot;
#   2. scripts/push_vs_time.py on them: the validation seed (7), with the Fig. 5 disturbance (the score
#      is the mean of the undisturbed and disturbed success: a continued run can keep one and lose the
#      other, assets/checkpoints/planner_tilt_penalty/continued_4080);
#   3. Table I on the pick: PASSES passes at seed 2024 (the first with --disturb), then each of SEEDS.
# $OUT/pick.tar.gz is packed after every step (a call cut short keeps what it measured); its
# pick/pvt/selected/ is the picked policy (the run's own export is its last iterate). On one H200
# (2026-12-24) five candidates (ten validation passes) and five Table I passes took 208 s, so it fits
# beside 6 minutes of training in one 600 s call, or runs in the next call on the warm machine:
#   PLANNERS=NAME SNAPSHOTS=1 MINUTES=6 EVAL=0 bash scripts/device/planners.sh; RUN=NAME bash scripts/device/pick_planner.sh
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
R=${RUNS_ROOT:-/tmp/runs}
run=${RUN:?RUN: the planner run to pick from (e.g. planner_tilt_penalty_no_entropy_bonus)}
snaps=$R/$run/snapshots
start=${LANDED_ROOT:-assets/checkpoints}/$run
if ! ls -d "$snaps"/it_* > /dev/null 2>&1; then
  echo "pick_planner: $snaps has no snapshots: train $run with SNAPSHOTS=1 first"; exit 2
fi
W=${PICK_ROOT:-/tmp}; P=$W/pick; rm -rf "$P"; mkdir -p "$P/candidates"
pack() { tar -czf "$OUT/pick.tar.gz" -C "$W" pick; }
# the committed policy as a candidate: did the training since help? (its iteration: the ledger's last)
if [ -f "$start/export/policy.pt" ] && [ -f "$start/ledger.jsonl" ]; then
  it0=$(tail -1 "$start/ledger.jsonl" | python -c "import json, sys; e = json.load(sys.stdin); print(e['iteration_end'], e['env_steps_end'])")
  read -r it0 steps0 <<< "$it0"
  mkdir -p "$P/candidates/it_$it0" && cp "$start/export"/policy.{pt,json} "$P/candidates/it_$it0/"
  echo "{\"iteration\": $it0, \"env_steps\": $steps0, \"wall_s\": 0.0}" > "$P/candidates/it_$it0/snapshot.json"
else
  it0=$(ls -d "$snaps"/it_* | sed 's/.*it_//' | sort -n | head -1)
fi
last=$(ls -d "$snaps"/it_* | sed 's/.*it_//' | sort -n | tail -1)
for d in "$snaps"/it_*; do
  it=${d##*it_}
  if [ "$it" = "$last" ] || [ $(((it - it0) % ${STRIDE:-100})) -eq 0 ]; then cp -r "$d" "$P/candidates/"; fi
done
echo "candidates: $(ls "$P/candidates" | sort -t_ -k2 -n | tr '\n' ' ')"
E=(--episodes "${EPISODES:-1000}" --episode-seconds "${EPISODE_SECONDS:-25}" --device "${DEVICE:-cuda}")
timeout "${PICK_S:-240}" python scripts/push_vs_time.py $P/candidates --out $P/pvt --disturb "${E[@]}" 2>&1 \
  | tee $P/push_vs_time.log | grep -v "^\s*$" | tail -8
pack
[ -f $P/pvt/selected/policy.pt ] || { echo "pick_planner: no pick (push_vs_time.py did not finish)"; exit 1; }
label=$(python -c "from helom.eval.push import run_label; print(run_label('$run'))")
ev=(python scripts/eval_push.py --policy $P/pvt/selected --label "$label" "${E[@]}")
for k in $(seq 1 "${PASSES:-3}"); do
  extra=(); [ "$k" = 1 ] && extra=(--disturb)
  timeout "${EVAL_S:-60}" "${ev[@]}" "${extra[@]}" --out "$P/table1_seed2024_pass$k.json" 2>&1 | grep -v "^\s*$" | tail -3
  pack
done
for s in ${SEEDS-2025 2026}; do
  timeout "${EVAL_S:-60}" "${ev[@]}" --seed "$s" --out "$P/table1_seed$s.json" 2>&1 | grep -v "^\s*$" | tail -2
  pack
done
save_warp_cache
