#!/usr/bin/env bash
# On the GPU machine (after .device/c2/recv.sh): HeLoM's Planner and the paper's four ablations trained
# side by side on one GPU with the same wall-time budget and env count, then Table I (1000 episodes each),
# the disturbance test and out-of-distribution objects (all in $OUT/evals.tar.gz). With ACNET=<npz>, also
# the hybrid and network-only controllers continued from the picked controller (issue 4, part 6).
#   MINUTES=6.5 ACNET=assets/actuator_nets/standin/actuator_net.npz bash scripts/device/planners.sh
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
R=/tmp/runs
# The controller: CONTROLLER if given, else the run of controllers.sh whose Table II errors, each divided
# by the paper's, sum lowest.
pick=$(python - <<'PY'
import glob, json, os
best = None
for f in glob.glob("/tmp/runs/eval_tracking_*.json"):
    score = sum(r["mean_abs"] / r["paper_mean_abs"] for r in json.load(open(f))["rows"])
    name = os.path.basename(f)[len("eval_tracking_") : -len(".json")]
    print(f"{name}: sum of error/paper {score:.3f}", file=__import__("sys").stderr)
    if best is None or score < best[0]:
        best = (score, name)
print(best[1] if best else "")
PY
)
C=${CONTROLLER:-${pick:+$R/$pick/export/policy.pt}}
C=${C:-assets/checkpoints/controller/policy.pt}
echo "controller for the planners: $C"
# The planner's CUDA graph: PlannerEnv falls back to eager steps with a RuntimeWarning if its capture
# fails (grep the train.logs for "capture"), so no separate check spends the call's time on it.
# FRICTION: the object-ground friction rule; "average" is PhysX's (the paper's simulator), see
# assets/checkpoints/planner/README.md (the committed 50-iteration planners were trained with "max").
common="--stage planner --controller $C --num-envs ${NUM_ENVS:-2048} --iterations 100000 --seed ${SEED:-1}"
common="$common --env friction_combine=${FRICTION:-average}"
runs=(planner "$common"
  planner_no_curriculum "$common --no-curriculum"
  planner_no_turn_reward "$common --no-turn-reward"
  planner_no_phase_weights "$common --no-phase-weights"
  planner_no_smoothness "$common --no-smoothness")
if [ -n "${ACNET:-}" ] && [ -n "$pick" ]; then
  # The paper's refinement: continue the picked PD-trained controller with the actuator network on the
  # walking legs (hybrid) or on all legs, from its last full checkpoint (same envs, same reward settings).
  extra=""; [ "$pick" = controller_tight ] && extra=$(cat /tmp/runs_tight_args)
  last=$(ls -t "$R/$pick"/model_*.pt | head -1)
  a="--num-envs ${CONTROLLER_ENVS:-4096} --iterations 100000 --seed ${SEED:-1} $extra --actuator-net $ACNET"
  for j in walking all; do
    name=acnet_$j; mkdir -p "$R/$name"; cp "$last" "${last%.pt}.json" "$R/$name/"
    runs+=("$name" "$a --acnet-joints $j")
  done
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
