#!/usr/bin/env bash
# On the GPU machine (after recv.sh): one planner's Table I (with the ablations trained beside it on this
# machine), the disturbance test with the OOD heavy / large objects, and the irregular objects, each
# under its own time limit, packed into $OUT/evals.tar.gz after every step (a call cut short keeps what
# it measured). planners.sh ends with it; alone it is an evaluation-only call, for a run trained by an
# earlier call on this (warm) machine, else for the committed one:
#   RUN=planner_tilt_penalty EVAL_S=80 EVAL_ROBUST_S=100 EVAL_IRREGULAR_S=300 bash scripts/device/eval_planner.sh
# Each eval_push.py call measures Table I first (its robustness rows sit beside it), so the three
# limits each need ~40 s for that part on one H200 at 1000 episodes; the irregular objects' first one
# took 67-154 s more (its meshes' model), the other five ~7 s each: 200 s ended a pass after four.
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
R=${RUNS_ROOT:-/tmp/runs}
run=${RUN:-planner}
policy=$R/$run/export
[ -f "$policy/policy.pt" ] || policy=assets/checkpoints/$run/export  # not trained on this machine
label=$(python -c "from helom.eval.push import run_label; print(run_label('$run'))")
abl=""
for k in no_curriculum no_turn_reward no_phase_weights no_smoothness; do
  # (an ablation evaluated as RUN is the first row already, under its Table I name: not twice)
  [ "planner_$k" != "$run" ] && [ -f "$R/planner_$k/export/policy.pt" ] && abl="$abl $k=$R/planner_$k/export"
done
# without CONTROLLER each planner runs with the controller it was trained on (its sidecar)
ctrl=()
[ -n "${CONTROLLER:-}" ] && ctrl=(--controller "$CONTROLLER")
ev=(python scripts/eval_push.py --policy "$policy" --label "${LABEL:-$label}" "${ctrl[@]}"
  --episodes "${EPISODES:-1000}" --device "${DEVICE:-cuda}")
echo "evaluating $policy as '${LABEL:-$label}'"
E=/tmp/evals; rm -rf $E; mkdir -p $E
pack() { tar -czf "$OUT/evals.tar.gz" -C /tmp evals; }
# shellcheck disable=SC2086  # abl is a word list on purpose
timeout "${EVAL_S:-100}" "${ev[@]}" --ablation-dirs $abl --out $E/eval_push.json 2>&1 | tee $E/eval_push.log | grep -v "^\s*$" | tail -12
pack
timeout "${EVAL_ROBUST_S:-60}" "${ev[@]}" --disturb --ood heavy large --out $E/eval_push_robust.json 2>&1 | tee $E/eval_push_robust.log | tail -8
pack
timeout "${EVAL_IRREGULAR_S:-40}" "${ev[@]}" --ood irregular --out $E/eval_push_irregular.json 2>&1 | tee $E/eval_push_irregular.log | tail -4
pack
save_warp_cache
