#!/usr/bin/env bash
# On the GPU machine (after the last chunk's recv.sh, see scripts/device/stage.sh): the per-axis
# Controller runs of issue 12, side by side on one GPU, each within MINUTES of wall time and resumable
# (runs.sh: /tmp/runs/NAME while the machine stays warm, else a light checkpoint carried in as
# .device/resume/NAME/model_light.pt (scripts/device/restore_light.sh NAME: from git history), else the
# committed assets/checkpoints/NAME/model_light.pt, which travels in the working tree). Then, with EVAL=1, the
# per-axis Table II of each final policy on the nominal simulator (helom.eval, domain randomization off;
# stage 2's controllers on the measured-robot stand-in) (eval_NAME.json in $OUT/controller_evals.tar.gz).
# Each run's archive carries its ledger line (ledger_entry.json).
#   MINUTES=7 EVAL=1 [TIME_EVAL=1] bash scripts/device/controllers.sh   (TIME_EVAL: tracking_vs_time of the snapshots)
#   VARIANTS="controller_hybrid controller_acnet_all" MINUTES=5 EVAL=1 bash scripts/device/controllers.sh   (stage 2)
#
# The variants differ only in the paper-silent reward sigmas; all sample commands the same way (our
# choices, see docs/CONTROLLER_TRAINING.md): v_y in [-0.45, 0.45] (Table II evaluates
# [-0.4, 0.4]), 30 % single-axis draws (only one of v_x, v_y, w_z non-zero), 10 % standing draws, a
# command held 5 s (the Planner changes commands every step; 10 s held left few transitions).
set -uo pipefail
source scripts/device/env.sh  # PYTHONPATH, PYTHONUNBUFFERED, the carried Warp kernel cache
source scripts/device/seed_parent.sh  # seed_from_parent: a fine-tune starts from its parent
COMMON="--num-envs ${NUM_ENVS:-4096} --iterations 100000 --seed ${SEED:-1} --snapshots"
COMMON+=" --env commands.vy_range=[-0.45,0.45] --env commands.single_axis_prob=0.3"
COMMON+=" --env commands.stand_prob=0.1 --env commands.resample_steps=250"
AXES="$COMMON --env rewards.sigma_xy=0.05 --env rewards.sigma_z=0.1"
TIGHT="$COMMON --env rewards.sigma_xy=0.02 --env rewards.sigma_z=0.05"
AXES_P="$AXES --env rewards.sigma_p=0.005"  # ctrl_axes_p's settings: the controller of record's, continued below
ACNET=${ACNET:-assets/actuator_nets/standin/actuator_net.npz}  # stage 2's actuator network (the stand-in's)
runs=()  # VARIANTS: which to train (by default the next foot fine-tune of the planner's controller)
for v in ${VARIANTS:-ctrl_axes_p2}; do
  parent=""
  case $v in
    ctrl_axes) runs+=(ctrl_axes "$AXES --env rewards.sigma_p=0.002") ;;
    ctrl_axes_tight) runs+=(ctrl_axes_tight "$TIGHT --env rewards.sigma_p=0.001") ;;
    # Both met every velocity row but ignore the foot target: with sigma_p 0.002 (0.001) a 0.1 m error
    # earns exp(-0.01 / 0.002) = 0.007 of r_tracking_p, no gradient to follow. Each is fine-tuned with
    # sigma_p 0.005 (0.135 there; the committed controller learned foot x / y to 3 mm with it).
    ctrl_axes_p) runs+=(ctrl_axes_p "$AXES_P") parent=ctrl_axes ;;
    ctrl_axes_tight_p) runs+=(ctrl_axes_tight_p "$TIGHT --env rewards.sigma_p=0.005") parent=ctrl_axes_tight ;;
    # Then, once the feet follow their targets: 0.005 leaves a 13 mm error 97 % of the reward (the
    # committed controller kept a constant 11-14 mm foot z error with it; paper 8 mm), 0.002 88 %.
    # ctrl_axes_p (foot x / y / z 0.015 / 0.029 / 0.015 m) has its light checkpoint in git history (carry it:
    # bash scripts/device/restore_light.sh ctrl_axes_p, then carry .device/resume/ctrl_axes_p);
    # ctrl_axes_tight_p without one (it missed all three foot rows), so its p2 needs it retrained first.
    ctrl_axes_p2) runs+=(ctrl_axes_p2 "$AXES --env rewards.sigma_p=0.002") parent=ctrl_axes_p ;;
    # and the next step of that chain once p2 is trained: 0.0008 keeps 0.75 of the reward at 15 mm (the
    # error ctrl_axes_p holds at its default foot target), 0.92 at the paper's 8 mm, 0.04 at 50 mm
    ctrl_axes_p3) runs+=(ctrl_axes_p3 "$AXES --env rewards.sigma_p=0.0008") parent=ctrl_axes_p2 ;;
    ctrl_axes_tight_p2) runs+=(ctrl_axes_tight_p2 "$TIGHT --env rewards.sigma_p=0.002") parent=ctrl_axes_tight_p ;;
    # ctrl_axes_p's foot y error is the inward reach: held targets 0.10 / 0.15 / 0.20 / 0.25 m inward stop
    # 0.022 / 0.050 / 0.082 / 0.116 m short (plain MuJoCo) although every one is reachable within the joint
    # limits (no self-collision in the model), and the policy's own hip target stops there (it does not
    # ask for more); outward to 0.25 m it is within 11 mm. Table II draws y offsets in [-0.3, 0.3], the
    # paper's training range is [-0.2, 0.2]: train on the evaluated range (docs/CONTROLLER_TRAINING.md).
    ctrl_axes_py) runs+=(ctrl_axes_py "$AXES_P --env commands.foot_offset_y=[-0.3,0.3]")
      parent=ctrl_axes_p ;;
    # Stage 2 of the paper (III-C.1; issue 12 item 4): the PD-trained controller of record (ACNET_PARENT,
    # default ctrl_axes_p, whose reward and command settings these are) continued with the actuator
    # network on the walking legs and PD on the front legs (HeLoM's hybrid), or on all 18 joints (Table
    # II's "AcNet only"). The names are Table II's
    # default checkpoints (helom/figures/common.py); EVAL measures them on the measured-robot stand-in,
    # the "robot" Table II runs on, where a PD-trained controller is measured too.
    controller_hybrid) runs+=(controller_hybrid "$AXES_P --actuator-net $ACNET --acnet-joints walking")
      parent=${ACNET_PARENT:-ctrl_axes_p} ;;
    controller_acnet_all) runs+=(controller_acnet_all "$AXES_P --actuator-net $ACNET --acnet-joints all")
      parent=${ACNET_PARENT:-ctrl_axes_p} ;;
    *) echo "VARIANTS: unknown variant $v (ctrl_axes, ctrl_axes_tight, ctrl_axes_p, ctrl_axes_tight_p, ctrl_axes_p2, ctrl_axes_p3, ctrl_axes_tight_p2, ctrl_axes_py, controller_hybrid, controller_acnet_all)"; exit 2 ;;
  esac
  # a fine-tune with no checkpoint of its own yet starts from its parent's newest (seed_parent.sh)
  [ -n "$parent" ] && seed_from_parent "$v" "$parent" VARIANTS
done
SNAP_EVERY=${SNAP_EVERY:-250} bash scripts/device/runs.sh "${runs[@]}"
# Evaluations go into one archive ($OUT/controller_evals.tar.gz): the device tool returns at most 8 files.
EV=${EVALS_ROOT:-/tmp/controller_evals}
if [ -n "${EVAL:-}" ]; then
  rm -rf "$EV" && mkdir -p "$EV"
  for ((i = 0; i < ${#runs[@]}; i += 2)); do
    name=${runs[i]} run=${RUNS_ROOT:-/tmp/runs}/${runs[i]}
    [ -f "$run/export/policy.pt" ] || continue
    # a run trained with the actuator network (stage 2) on the stand-in with Table II's settings; the
    # PD-trained ones on the nominal simulator, where planners.sh picks the planner's controller
    robot=()
    if [[ ${runs[i + 1]} == *--actuator-net* ]]; then
      robot=(--standin "$(python -c 'import json; from helom.figures.table2 import STANDIN; print(json.dumps(STANDIN))')")
    fi
    timeout "${EVAL_S:-150}" python scripts/eval_tracking.py --policy "$run/export/policy.pt" ${robot[@]+"${robot[@]}"} \
      --device "${DEVICE:-cuda}" --num-envs "${EVAL_ENVS:-1020}" --seconds "${EVAL_SECONDS:-20}" --no-domain-rand \
      --out "$EV/eval_$name.json" 2>&1 | grep -v "Warp CUDA warning"
    [ ${#robot[@]} -eq 0 ] && cp "$EV/eval_$name.json" "${RUNS_ROOT:-/tmp/runs}/eval_tracking_$name.json" 2>/dev/null  # planners.sh picks by it
    if [ -n "${TIME_EVAL:-}" ] && [ -d "$run/snapshots" ]; then
      # issue 12 item 3: GPU minutes and env steps to the target, from every snapshot of the run
      timeout "${TIME_EVAL_S:-200}" python scripts/tracking_vs_time.py "$run/snapshots" --out "$EV/tvt_$name" \
        --device "${DEVICE:-cuda}" --num-envs "${EVAL_ENVS:-1020}" --no-domain-rand 2>&1 | grep -v "Warp CUDA warning" | tail -5
      rm -f "$OUT/${name}_snapshots.tar.gz"  # evaluated here: the snapshots need not come back
    fi
    tar -czf "$OUT/controller_evals.tar.gz" -C "$(dirname "$EV")" "$(basename "$EV")"  # after each: a cut call keeps the rest
  done
fi
[ -n "${CACHE:-}" ] && save_warp_cache
ls -la "$OUT"
