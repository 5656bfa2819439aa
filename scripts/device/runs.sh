#!/usr/bin/env bash
# On the GPU machine (after the last chunk's recv.sh: scripts/device/stage.sh): several training runs side by side on one GPU, each
# within a wall-time budget, each packed into one archive under $OUT (the device tool brings back at
# most 8 files). Runs live in /tmp/runs/NAME (kept while the machine stays warm; a rerun of the same
# NAME resumes from its newest checkpoint; a run with none there continues $RESUME_ROOT/NAME/model_light.pt
# if that was carried in (default .device/resume), else the committed assets/checkpoints/NAME/model_light.pt
# that scripts/device/land_run.py landed from an earlier session).
#   MINUTES=8 bash scripts/device/runs.sh controller "--num-envs 4096 --iterations 3000 --seed 1" \
#                                         planner "--stage planner --controller ... --seed 1"
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
source scripts/device/seed_parent.sh  # resume_source: where a run continues from
RUNS=${RUNS_ROOT:-/tmp/runs} PACK=${PACK_ROOT:-/tmp/pack}
names=()
# A run that trained before (its committed ledger.jsonl) and has no checkpoint here, carried or committed:
# its light checkpoint was moved to git history when the run finished (the folder's README names the
# commit; `git show COMMIT:PATH > PATH` restores it). Stop rather than train it again from scratch.
for ((i = 1; i < $#; i += 2)); do
  name=${!i} landed=${LANDED_ROOT:-assets/checkpoints}/${!i}
  if [ -z "$(resume_source "$name")" ] && [ -f "$landed/ledger.jsonl" ]; then
    echo "$name: trained before ($landed/ledger.jsonl) but its model_light.pt is not in this tree: restore it" \
      "from git history (its commit: $landed/README.md) and carry it (bash scripts/device/restore_light.sh $name)" \
      "to continue it, or name a new run"
    exit 2
  fi
done
t_start=$(date +%s)
while [ $# -ge 2 ]; do
  name=$1 args=$2; shift 2
  run=$RUNS/$name; mkdir -p "$run"
  resume=""
  # this machine's newest, else one carried from an earlier session, else the committed run (it travels
  # in the working tree itself)
  last=$(resume_source "$name")
  if [ -n "$last" ] && [ "${last#"$run"/}" = "$last" ]; then
    cp "$last" "$run/model_light.pt" && echo "$name: continues $last" && last=$run/model_light.pt
  fi
  [ -n "$last" ] && resume="--resume $last"
  if [ -f "$run/train.log" ]; then wc -l <"$run/train.log" >"$run/.since_line"; else echo 0 >"$run/.since_line"; fi
  echo "$args" >"$run/.args"
  # shellcheck disable=SC2086  # args is a word list on purpose
  python scripts/train.py --device "${DEVICE:-cuda}" --max-minutes "${MINUTES:-8}" --save-interval "${CHUNK:-50}" \
    --log-dir "$run" --no-progress $args $resume >>"$run/train.log" 2>&1 &
  names+=("$name")
done
wait
wall=$(( $(date +%s) - t_start ))
for name in "${names[@]}"; do
  run=$RUNS/$name
  echo "== $name"; grep -v "^\s*$" "$run/train.log" | tail -4
  pack=$PACK/$name; rm -rf "$pack"; mkdir -p "$pack/export"
  last=$(ls -t "$run"/model_*.pt 2>/dev/null | head -1)
  if [ -n "$last" ]; then
    python scripts/device/light_checkpoint.py "$last" "$pack/model_light.pt"
    cp "${last%.pt}.json" "$pack/model.json"
  fi
  cp "$run"/training_curves.png "$run"/train.log "$run"/train_config.json "$pack/" 2>/dev/null  # train_config.json: the resolved tree
  # one ledger line for this call (appended locally to the committed run's ledger.jsonl)
  python scripts/device/ledger.py "$run" --since-line "$(cat "$run/.since_line")" --wall "$wall" \
    --args "$(cat "$run/.args")" --out "$pack/ledger_entry.json" >/dev/null || echo "$name: no ledger entry"
  cp "$run"/export/* "$pack/export/" 2>/dev/null
  tar -czf "$OUT/$name.tar.gz" -C "$PACK" "$name"
  if [ -d "$run/snapshots" ]; then  # --snapshots: every SNAP_EVERY-th iteration's policy, in its own archive
    snaps=()
    for d in "$run"/snapshots/it_*; do
      it=${d##*it_}; [ $((it % ${SNAP_EVERY:-200})) -eq 0 ] && snaps+=("snapshots/it_$it")
    done
    [ ${#snaps[@]} -gt 0 ] && tar -czf "$OUT/${name}_snapshots.tar.gz" -C "$run" "${snaps[@]}"
  fi
done
ls -la "$OUT"
