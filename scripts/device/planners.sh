#!/usr/bin/env bash
# On the GPU machine (after the last chunk's recv.sh, see scripts/device/stage.sh): HeLoM's Planner (and,
# with PLANNERS, the paper's four ablations side by side with the same wall-time budget and env count),
# resumable from the committed light checkpoints (runs.sh), then Table I (1000 episodes each),
# the disturbance test and out-of-distribution objects (all in $OUT/evals.tar.gz). (The hybrid and
# network-only controllers of stage 2 are controllers.sh's VARIANTS controller_hybrid / controller_acnet_all.)
#   MINUTES=6.5 bash scripts/device/planners.sh
#   PLANNERS=planner_no_turn_reward MINUTES=9.1 EVAL=0 bash scripts/device/planners.sh   (one run per call: two
#     side by side ran 9 % slower end to end than one alone, docs/PERFORMANCE.md)
#   PLANNERS=planner_tilt_penalty MINUTES=8 bash scripts/device/planners.sh   # the named variant (issue 14),
#     fine-tuned from HeLoM's newest checkpoint (seed_parent.sh), evaluated under its own name
#   PLANNERS=planner_tilt_penalty_no_entropy_bonus SNAPSHOTS=1 MINUTES=8.3 EVAL=0 bash scripts/device/planners.sh
#     (then, on the warm machine: python scripts/push_vs_time.py /tmp/runs/NAME/snapshots --out $OUT/pvt \
#      --episodes 1000 --disturb --every 100 --device cuda; $OUT/pvt/selected is the snapshot to report)
#   PLANNERS=planner_no_phase_weights MINUTES=8 EVAL=0 BENCH_UPDATE=1 bash scripts/device/planners.sh   (and then
#     the PPO update's benchmark on the run's newest checkpoint: $OUT/bench_update/, issue 13)
#   MINUTES=8.3 EVAL=0 bash scripts/device/planners.sh   # train only; then, on the warm machine:
#   RUN=planner EVAL_S=80 EVAL_ROBUST_S=100 EVAL_IRREGULAR_S=300 bash scripts/device/eval_planner.sh
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
source scripts/device/seed_parent.sh  # seed_from_parent: a variant starts from HeLoM's run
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
# PLANNERS: which runs (HeLoM's alone by default; the four ablations each with the same env-step budget
# as HeLoM's final run). Every run gets HeLoM's 16384 envs, side by side too: an ablation on fewer envs
# would not be trained as HeLoM was (the batch is part of the method). NUM_ENVS overrides it.
planners=(${PLANNERS:-planner})
envs=${NUM_ENVS:-16384}
# ITERATIONS: at most this many iterations this call (MINUTES stops it first when shorter), so that an
# ablation stops at HeLoM's final env-step budget (iteration 2430, 955.5 M env steps): 2430 minus the
# iteration its ledger ends at
common="--stage planner --controller $C --num-envs $envs --iterations ${ITERATIONS:-100000} --seed ${SEED:-1}"
common="$common --env friction_combine=${FRICTION:-average}"
# SNAPSHOTS=1: export the policy every CHUNK (50) iterations into the run's snapshots/, for
# scripts/push_vs_time.py on the warm machine (the snapshot to report, picked on validation episodes)
[ -n "${SNAPSHOTS:-}" ] && common="$common --snapshots"
# PPOConfig.lr_on_device (a fused Adam reading a 0-d CUDA tensor as its rate): a few seconds' check that
# this torch build steps one, else the run falls back to the host-float rate instead of failing the call
if ! python -c "
import torch
p = torch.nn.Parameter(torch.ones(4, device='cuda')); lr = torch.tensor(1e-3, device='cuda')
o = torch.optim.Adam([p], lr=lr, fused=True); p.sum().backward(); o.step(); lr.mul_(1.5); o.step()
torch.cuda.synchronize(); assert torch.isfinite(p).all()" 2>&1 | tail -3; then
  echo "lr_on_device: this torch's fused Adam does not step with a device-tensor rate; training with the host rate"
  common="$common --set runner.ppo.lr_on_device=false"
fi
runs=()
for k in "${planners[@]}"; do
  case $k in
    planner) runs+=(planner "$common") ;;
    planner_no_curriculum) runs+=("$k" "$common --no-curriculum") ;;
    planner_no_turn_reward) runs+=("$k" "$common --no-turn-reward") ;;
    planner_no_phase_weights) runs+=("$k" "$common --no-phase-weights") ;;
    planner_no_smoothness) runs+=("$k" "$common --no-smoothness") ;;
    # a named variant beside HeLoM (issue 14), fine-tuned from HeLoM's run (its newest checkpoint)
    planner_tilt_penalty) runs+=("$k" "$common --preset tilt_penalty"); seed_from_parent "$k" planner PLANNERS ;;
    # its fine-tuning without the entropy bonus, from its committed it-3280 checkpoint (its README)
    planner_tilt_penalty_no_entropy_bonus) runs+=("$k" "$common --preset tilt_penalty --preset no_entropy_bonus")
      seed_from_parent "$k" planner_tilt_penalty PLANNERS ;;
    # and with the Fig. 5 disturbance in half its training episodes (--preset disturb), from its it-3980
    # light checkpoint (in git history: carry it in as .device/resume/NAME/model_light.pt, its README)
    planner_tilt_penalty_no_entropy_bonus_disturb)
      runs+=("$k" "$common --preset tilt_penalty --preset no_entropy_bonus --preset disturb")
      seed_from_parent "$k" planner_tilt_penalty_no_entropy_bonus PLANNERS ;;
    *) echo "PLANNERS: unknown run $k (planner, planner_no_curriculum, planner_no_turn_reward, planner_no_phase_weights, planner_no_smoothness, planner_tilt_penalty, planner_tilt_penalty_no_entropy_bonus, planner_tilt_penalty_no_entropy_bonus_disturb)"; exit 2 ;;
  esac
done
bash scripts/device/runs.sh "${runs[@]}"
# Table I and robustness of the first run of PLANNERS (HeLoM's by default; a variant under its own name).
# EVAL=0 leaves them to a later evaluation-only call (eval_planner.sh), so this call trains longer.
if [ "${EVAL:-1}" = 0 ]; then save_warp_cache; else RUN=${planners[0]} CONTROLLER=$C bash scripts/device/eval_planner.sh; fi
# BENCH_UPDATE=1: then, on the same machine, the first run's PPO update timed as trained and one change at
# a time on its newest checkpoint (scripts/bench_update.py, issue 13: a few updates per variant, and a profiled one),
# into $OUT/bench_update/; BENCH_UPDATE_ARGS adds arguments (e.g. --variants), BENCH_UPDATE_S bounds it.
if [ -n "${BENCH_UPDATE:-}" ]; then
  ck=$(ls -t "$R/${planners[0]}"/model_*.pt 2>/dev/null | head -1)
  if [ -n "$ck" ]; then
    # shellcheck disable=SC2086  # BENCH_UPDATE_ARGS is a word list on purpose
    timeout "${BENCH_UPDATE_S:-150}" python scripts/bench_update.py "$ck" --device "${DEVICE:-cuda}" --profile \
      --out "$OUT/bench_update" ${BENCH_UPDATE_ARGS:-} 2>&1 | grep -v "^\s*$" | tail -12
  else
    echo "BENCH_UPDATE: no checkpoint of ${planners[0]} in $R/${planners[0]}"
  fi
fi
ls -la "$OUT"
