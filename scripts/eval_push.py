"""Evaluate trained Planners as in the paper's Table I, and their robustness (Fig. 5, out-of-distribution).

    python scripts/eval_push.py --policy runs/planner --controller runs/controller/export --episodes 1000 \
        --device cuda --ablation-dirs no_curriculum=runs/planner_no_curriculum \
        no_turn_reward=runs/planner_no_turn_reward no_phase_weights=runs/planner_no_phase_weights \
        no_smoothness=runs/planner_no_smoothness --disturb --ood heavy large irregular

Each method runs `--episodes` randomized episodes under the training distributions (paper IV-A): the
object table, ground friction U(0.3, 1.0), robot and object poses as in training, targets from the
full curriculum range (no curriculum), Table IV randomization of the robot. An episode succeeds when
the object is within 0.05 m and 5 deg of the target before 25 s; the average completion time is
over the successful episodes. Every method sees the same episodes (same seed, same world layout).
`--policy` / `--ablation-dirs` take an export folder, a run folder (its export/policy.pt), a
policy.pt or a checkpoint model_<it>.pt; ablation keys may be left out when the folder name holds
one (e.g. runs/planner_no_smoothness). Without `--controller` each planner runs with the controller
it was trained on (its policy.json's env.controller.source).

Robustness (HeLoM policy only):
  --disturb   the object is pushed sideways (perpendicular to its path to the target) by U(0.2, 0.4) m
              and turned by +-U(20, 45) deg once, when it has covered 40 % of its start distance or
              at 8 s, whichever comes first (the human disturbance of Fig. 5, as a scripted test);
  --ood heavy     masses U(15, 25) kg (training: U(5, 15));
  --ood large     length U(0.5, 0.7), width U(0.5, 0.6), height U(0.6, 0.75) m (training: 0.3-0.5,
                  0.25-0.5, 0.45-0.6);
  --ood irregular the cached coacd objects of assets/objects (set_n6_seed0.json, or every cached
                  folder), the episodes split evenly over them; only their friction and the ground's
                  are randomized.
Prints the table with the paper's values beside ours and writes everything to --out (JSON); each
method's result also holds per-object success rates ("per_object") and how often each front foot touched
the object ("front_foot_contact": share of the steps, successes and failures apart). The evaluation is
helom.eval.push.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import torch  # noqa: E402

from helom.envs.planner import FRICTION_COMBINE  # noqa: E402
from helom.eval.push import (  # noqa: E402
    ABLATIONS,
    OOD_KINDS,
    TABLE_I,
    TEST_SEED,
    NoIrregularObjects,
    ablation_paths,
    evaluate,
)
from helom.sim.device import DeviceError, resolve_device  # noqa: E402

__all__ = ["TABLE_I", "main", "parse_args"]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--policy", type=Path, required=True, help="HeLoM planner: export/run folder, policy.pt or checkpoint"
    )
    p.add_argument(
        "--controller",
        type=Path,
        default=None,
        help="frozen controller: export folder, policy.pt or checkpoint (default: the one each planner "
        "was trained on, named in its policy.json)",
    )
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--device", default="cuda", help="cpu, cuda or cuda:N")
    p.add_argument("--num-envs", type=int, default=None, help="parallel worlds (default: --episodes)")
    p.add_argument(
        "--seed", type=int, default=TEST_SEED, help="seed of the evaluation episodes (not a training seed)"
    )
    p.add_argument(
        "--ablation-dirs",
        nargs="*",
        default=[],
        metavar="KEY=PATH",
        help=f"ablation policies, KEY in {sorted(ABLATIONS)}",
    )
    p.add_argument(
        "--friction-combine",
        choices=FRICTION_COMBINE,
        default=None,
        help="object-ground friction from the two sampled coefficients (PlannerEnvConfig.friction_combine); "
        "default: each planner's training setting (its sidecar)",
    )
    p.add_argument("--disturb", action="store_true", help="also run the mid-push disturbance test (HeLoM)")
    p.add_argument(
        "--ood",
        nargs="*",
        default=[],
        choices=OOD_KINDS,
        help="also run out-of-distribution objects (HeLoM)",
    )
    p.add_argument("--episode-seconds", type=float, default=25.0, help="time limit (paper: 25 s)")
    p.add_argument(
        "--out", type=Path, default=None, help="JSON results (default: <policy folder>/eval_push.json)"
    )
    p.add_argument(
        "--action-std-from",
        type=Path,
        default=None,
        metavar="CHECKPOINT",
        help="sample the --policy planner's actions with this training checkpoint's action noise "
        "(model_<it>.pt / model_light.pt), as PPO does in training: a diagnostic of the mean action",
    )
    p.add_argument(
        "--label",
        default=None,
        help="name of the --policy planner's rows (default 'HeLoM'; a named variant: 'HeLoM + tilt penalty')",
    )
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    try:
        device = resolve_device(a.device)
    except DeviceError as e:
        sys.exit(f"error: {e}")
    if a.episodes < 1:
        sys.exit("error: --episodes must be >= 1")
    try:
        methods = {**ablation_paths(a.ablation_dirs), "helom": a.policy}
    except ValueError as e:
        sys.exit(f"error: {e}")
    out = a.out
    if out is None:
        base = a.policy if a.policy.is_dir() else a.policy.parent
        out = base / "eval_push.json"

    def save(results: dict, complete: bool) -> None:
        # After every method, so a run cut short (a time limit) keeps what it measured; the folder is
        # made only then, so a bad --policy leaves nothing behind.
        results["complete"] = complete
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(results, indent=2))

    try:
        with torch.inference_mode():  # not torch.set_grad_enabled(False): main() runs inside tests too
            evaluate(
                methods,
                a.controller,
                episodes=a.episodes,
                device=device,
                seed=a.seed,
                num_envs=a.num_envs,
                episode_seconds=a.episode_seconds,
                friction_combine=a.friction_combine,
                disturb=a.disturb,
                ood=a.ood,
                save=save,
                label=a.label,
                action_std_from=a.action_std_from,
            )
    except (NoIrregularObjects, ValueError, FileNotFoundError) as e:  # SidecarError is a ValueError
        sys.exit(f"error: {e}")
    print(f"results: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
