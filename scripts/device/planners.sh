#!/usr/bin/env bash
# On the GPU machine (after the last chunk's recv.sh, see scripts/device/stage.sh): HeLoM's Planner (and,
# with PLANNERS, the paper's four ablations side by side with the same wall-time budget and env count),
# resumable from the committed light checkpoints (runs.sh), then Table I (1000 episodes each),
# the disturbance test and out-of-distribution objects (all in $OUT/evals.tar.gz). With ACNET=<npz>, also
# the hybrid and network-only controllers continued from the picked controller (issue 4, part 6).
#   MINUTES=6.5 bash scripts/device/planners.sh
#   PLANNERS="planner planner_no_curriculum" MINUTES=6.5 ACNET=assets/actuator_nets/standin/actuator_net.npz bash scripts/device/planners.sh
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
R=${RUNS_ROOT:-/tmp/runs}  # runs.sh's too
export R
# The controller: CONTROLLER if given, else the one whose worst Table II row (the paper's seven and the
# per-axis rows, error / paper's error) is lowest, among this machine's controllers.sh runs
# ($R/eval_tracking_NAME.json) and the committed ones (assets/checkpoints/NAME/eval_peraxis_nominal.json,
# nominal simulator, domain randomization off): the one closest to meeting every row.
pick=$(python - <<'PY'
import glob, json, os, sys
best = None
R = os.environ["R"]
found = [(f, f"{R}/{os.path.basename(f)[len('eval_tracking_'):-len('.json')]}/export/policy.pt")
         for f in glob.glob(f"{R}/eval_tracking_*.json")]
for f in glob.glob("assets/checkpoints/*/eval_peraxis_nominal.json"):
    d = os.path.dirname(f)
    found += [(f, q) for q in (f"{d}/export/policy.pt", f"{d}/policy.pt") if os.path.isfile(q)][:1]
for f, policy in found:
    e = json.load(open(f))
    worst = max(r["mean_abs"] / r["paper_mean_abs"] for r in e["rows"] + e.get("per_axis_rows", []))
    print(f"{policy}: worst row at {worst:.2f}x the paper's error", file=sys.stderr)
    if os.path.isfile(policy) and (best is None or worst < best[0]):
        best = (worst, policy)
print(best[1] if best else "")
PY
)
# A planner run that is continued keeps the controller it was trained on (its committed sidecar names
# it): its actions are commands for that controller. REPICK=1 trains on the pick instead.
trained_on=$(python -c "import json; print(json.load(open('assets/checkpoints/planner/export/policy.json'))['env']['controller']['source'])" 2>/dev/null)
if [ -z "${CONTROLLER:-}" ] && [ -z "${REPICK:-}" ] && [ -n "$trained_on" ] && [ -f "$trained_on" ]; then
  CONTROLLER=$trained_on && echo "the planner continues on the controller it was trained on: $trained_on"
fi
C=${CONTROLLER:-$pick}
C=${C:-assets/checkpoints/controller/policy.pt}
echo "controller for the planners: $C"
# The planner's CUDA graph: PlannerEnv falls back to eager steps with a RuntimeWarning if its capture
# fails (grep the train.logs for "capture"), so no separate check spends the call's time on it.
# FRICTION: the object-ground friction rule; "average" is PhysX's (the paper's simulator), see
# assets/checkpoints/planner/README.md (the 50-iteration ablation planners were trained with "max").
# PLANNERS: which runs (HeLoM's alone by default, on 16384 envs: 320 k env steps/s on one H100, see
# docs/PERFORMANCE.md; the four ablations later, each with the same env-step budget as HeLoM's final run).
planners=(${PLANNERS:-planner})
envs=${NUM_ENVS:-$([ ${#planners[@]} -eq 1 ] && echo 16384 || echo 2048)}
common="--stage planner --controller $C --num-envs $envs --iterations 100000 --seed ${SEED:-1}"
common="$common --env friction_combine=${FRICTION:-average}"
runs=()
for k in "${planners[@]}"; do
  case $k in
    planner) runs+=(planner "$common") ;;
    planner_no_curriculum) runs+=("$k" "$common --no-curriculum") ;;
    planner_no_turn_reward) runs+=("$k" "$common --no-turn-reward") ;;
    planner_no_phase_weights) runs+=("$k" "$common --no-phase-weights") ;;
    planner_no_smoothness) runs+=("$k" "$common --no-smoothness") ;;
    *) echo "PLANNERS: unknown run $k (planner, planner_no_curriculum, planner_no_turn_reward, planner_no_phase_weights, planner_no_smoothness)"; exit 2 ;;
  esac
done
if [ -n "${ACNET:-}" ] && [ -n "$pick" ]; then
  # The paper's refinement: continue the picked PD-trained controller with the actuator network on the
  # walking legs (hybrid) or on all legs, from its newest checkpoint (this machine's run, else the
  # committed light one) with the same env settings (its --env overrides: .args, else its ledger).
  pdir=$(dirname "$(dirname "$pick")")  # /tmp/runs/NAME or assets/checkpoints/NAME
  last=$(ls -t "$pdir"/model_*.pt 2>/dev/null | head -1)
  args=$(cat "$pdir/.args" 2>/dev/null || tail -1 "$pdir/ledger.jsonl" 2>/dev/null \
    | python -c "import json, sys; print(json.loads(sys.stdin.read())['args'])" 2>/dev/null)
  extra=$(echo "$args" | grep -o -- "--env [^ ]*" | tr "\n" " ")
  if [ -z "$last" ]; then
    echo "ACNET: $pick has no resumable checkpoint beside it: the actuator-network controllers are not trained"
  else
    a="--num-envs ${CONTROLLER_ENVS:-4096} --iterations 100000 --seed ${SEED:-1} $extra --actuator-net $ACNET"
    for j in walking all; do
      name=acnet_$j; mkdir -p "$R/$name"; cp "$last" "$R/$name/"; cp "${last%.pt}.json" "$R/$name/" 2>/dev/null
      runs+=("$name" "$a --acnet-joints $j")
    done
  fi
fi
bash scripts/device/runs.sh "${runs[@]}"
abl=""
for k in no_curriculum no_turn_reward no_phase_weights no_smoothness; do
  [ -f "$R/planner_$k/export/policy.pt" ] && abl="$abl $k=$R/planner_$k/export"
done
ev=(python scripts/eval_push.py --policy "$R/planner/export" --controller "$C" --episodes "${EPISODES:-1000}" --device "${DEVICE:-cuda}")
E=/tmp/evals; rm -rf $E; mkdir -p $E
pack() { tar -czf "$OUT/evals.tar.gz" -C /tmp evals; }  # after each step: a cut-short call keeps the rest
# shellcheck disable=SC2086
timeout "${EVAL_S:-100}" "${ev[@]}" --ablation-dirs $abl --out $E/eval_push.json 2>&1 | tee $E/eval_push.log | grep -v "^\s*$" | tail -12
pack
timeout "${EVAL_ROBUST_S:-60}" "${ev[@]}" --disturb --ood heavy large --out $E/eval_push_robust.json 2>&1 | tee $E/eval_push_robust.log | tail -8
pack
timeout "${EVAL_IRREGULAR_S:-40}" "${ev[@]}" --ood irregular --out $E/eval_push_irregular.json 2>&1 | tee $E/eval_push_irregular.log | tail -4
pack
save_warp_cache
ls -la "$OUT"
