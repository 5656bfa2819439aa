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
one (e.g. runs/planner_no_smoothness).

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
Prints the table with the paper's values beside ours and writes everything to --out (JSON).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import torch  # noqa: E402
import warp as wp  # noqa: E402

from helom import ASSETS  # noqa: E402
from helom.envs.planner import (  # noqa: E402
    FRICTION_COMBINE,
    OUTCOME_NAMES,
    OUTCOME_SUCCESS,
    PlannerEnv,
    PlannerEnvConfig,
    trained_friction_combine,
)
from helom.envs.planner_train import load_frozen_policy  # noqa: E402
from helom.objects import ObjectRanges  # noqa: E402
from helom.sim.device import DeviceError, resolve_device  # noqa: E402
from kernels.planner_rewards import PlannerTerminationConfig  # noqa: E402

TABLE_I = {  # key: (row name, paper success rate %, paper average time s)
    "no_curriculum": ("HeLoM w/o curriculum", 49.3, 21.4),
    "no_turn_reward": ("HeLoM w/o Key reward", 63.7, 18.31),
    "no_phase_weights": ("HeLoM w/o lambda_turn & lambda_push", 76.5, 16.9),
    "no_smoothness": ("HeLoM w/o smoothness loss", 89.6, 17.2),
    "helom": ("HeLoM", 95.6, 12.5),
}
"""Paper Table I (1000 simulated episodes). Its text gives 20 % for w/o curriculum, the table 49.3 %."""

OOD_RANGES = {
    "heavy": ObjectRanges(mass=(15.0, 25.0)),
    "large": ObjectRanges(length=(0.5, 0.7), width=(0.5, 0.6), height=(0.6, 0.75)),
}
DISTURB = {"fraction": 0.6, "latest_step": 400, "shift": (0.2, 0.4), "turn_deg": (20.0, 45.0)}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--policy", type=Path, required=True, help="HeLoM planner: export/run folder, policy.pt or checkpoint"
    )
    p.add_argument(
        "--controller",
        type=Path,
        required=True,
        help="frozen controller: export folder, policy.pt or checkpoint",
    )
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--device", default="cuda", help="cpu, cuda or cuda:N")
    p.add_argument("--num-envs", type=int, default=None, help="parallel worlds (default: --episodes)")
    p.add_argument(
        "--seed", type=int, default=2024, help="seed of the evaluation episodes (not a training seed)"
    )
    p.add_argument(
        "--ablation-dirs",
        nargs="*",
        default=[],
        metavar="KEY=PATH",
        help=f"ablation policies, KEY in {sorted(k for k in TABLE_I if k != 'helom')}",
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
        choices=("heavy", "large", "irregular"),
        help="also run out-of-distribution objects (HeLoM)",
    )
    p.add_argument("--episode-seconds", type=float, default=25.0, help="time limit (paper: 25 s)")
    p.add_argument(
        "--out", type=Path, default=None, help="JSON results (default: <policy folder>/eval_push.json)"
    )
    return p.parse_args(argv)


def ablation_paths(items: list[str]) -> dict[str, Path]:
    out: dict[str, Path] = {}
    keys = [k for k in TABLE_I if k != "helom"]
    for item in items:
        if "=" in item:
            key, path = item.split("=", 1)
        else:
            found = [k for k in keys if any(k in part for part in Path(item).absolute().parts)]
            if len(found) != 1:
                raise SystemExit(f"error: --ablation-dirs {item}: name no key of {keys}; write KEY=PATH")
            key, path = found[0], item
        if key not in keys:
            raise SystemExit(f"error: --ablation-dirs {item}: unknown key {key!r}, expected one of {keys}")
        out[key] = Path(path)
    return out


def irregular_folders() -> list[Path]:
    root = ASSETS / "objects"
    index = root / "set_n6_seed0.json"
    if index.is_file():
        folders = [root / o["name"] for o in json.loads(index.read_text())["objects"]]
    else:
        folders = sorted(p.parent for p in root.glob("*/manifest.json"))
    folders = [f for f in folders if (f / "manifest.json").is_file()]
    if not folders:
        raise SystemExit(
            f"error: --ood irregular: no cached objects under {root} (run scripts/make_objects.py)"
        )
    return folders


def run_episodes(
    planner,
    controller,
    episodes: int,
    a: argparse.Namespace,
    device: str,
    *,
    objects: ObjectRanges | None = None,
    irregular: Path | None = None,
    disturb: bool = False,
    label: str = "",
) -> dict:
    """`episodes` first episodes of fresh worlds; returns outcome counts, success rate and mean time."""
    n_env = min(episodes, a.num_envs or episodes)
    combine = getattr(a, "friction_combine", None) or trained_friction_combine(planner)
    cfg = PlannerEnvConfig(
        num_envs=n_env,
        device=device,
        seed=a.seed,
        use_curriculum=False,
        end_on_success=True,
        log_stats=False,
        objects=objects or ObjectRanges(),
        irregular_object=None if irregular is None else str(irregular),
        termination=PlannerTerminationConfig(episode_length_s=a.episode_seconds),
        friction_combine=combine,
    )
    env = PlannerEnv(cfg, controller)
    dev = env.device
    disturbed_t = wp.to_torch(env.disturbed)
    qpos_t, adr = wp.to_torch(env.core.sim.d.qpos), env.object_qposadr

    def goal_error() -> tuple[torch.Tensor, torch.Tensor]:
        # How far a failing method got: the object's distance and |yaw error| to its target.
        dist = torch.linalg.vector_norm(qpos_t[:, adr : adr + 2] - env.target_t[:, :2], dim=1)
        dyaw = torch.remainder(env.object_yaw() - env.target_t[:, 2] + math.pi, 2 * math.pi) - math.pi
        return dist, dyaw.abs()

    outcomes, times, disturbed, dist0s, dists, yaws = [], [], [], [], [], []
    remaining, rnd, t0 = episodes, 0, time.perf_counter()
    while remaining > 0:
        n = min(n_env, remaining)
        obs = env.reset()
        env.disturbed.zero_()
        recorded = torch.zeros(n_env, dtype=torch.bool, device=dev)
        outcome = torch.full((n_env,), -1, dtype=torch.int32, device=dev)
        t_done = torch.full((n_env,), float("nan"), device=dev)
        was_disturbed = torch.zeros(n_env, dtype=torch.bool, device=dev)
        dist0, _ = goal_error()
        dist, yaw_err = dist0.clone(), torch.zeros_like(dist0)
        for step in range(env.max_episode_length + 1):
            with torch.inference_mode():
                actions = planner.module(obs["policy"], obs["policy"][:, None])
            last_dist, last_yaw = goal_error()  # the state an episode ends in (the step below resets it)
            obs, _, done, _ = env.step(actions)
            if disturb:
                env.disturb_midway(
                    seed=a.seed * 1000 + rnd,
                    fraction=DISTURB["fraction"],
                    latest_step=DISTURB["latest_step"],
                    shift=DISTURB["shift"],
                    turn=tuple(math.radians(x) for x in DISTURB["turn_deg"]),
                )
            new = done & ~recorded
            outcome = torch.where(new, env.last_outcome_t.to(torch.int32), outcome)
            t_done = torch.where(new, env.last_time_t, t_done)
            was_disturbed = torch.where(new, disturbed_t.bool(), was_disturbed)
            dist = torch.where(new, last_dist, dist)
            yaw_err = torch.where(new, last_yaw, yaw_err)
            recorded |= done
            if (step + 1) % 50 == 0 and bool(recorded[:n].all()):
                break
        outcomes.append(outcome[:n].cpu())
        times.append(t_done[:n].cpu())
        disturbed.append(was_disturbed[:n].cpu())
        dist0s.append(dist0[:n].cpu())
        dists.append(dist[:n].cpu())
        yaws.append(yaw_err[:n].cpu())
        remaining -= n
        rnd += 1
    outcome = torch.cat(outcomes)
    t = torch.cat(times)
    ok = outcome == OUTCOME_SUCCESS
    res = {
        "episodes": int(outcome.numel()),
        "success_rate": 100.0 * float(ok.float().mean()),
        "avg_time_s": float(t[ok].mean()) if bool(ok.any()) else None,
        "outcomes": {name: int((outcome == code).sum()) for code, name in enumerate(OUTCOME_NAMES)},
        "seconds": round(time.perf_counter() - t0, 1),
        "friction_combine": combine,
    }
    d0, d1, y1 = torch.cat(dist0s), torch.cat(dists), torch.cat(yaws)
    res["goal_error"] = {  # at the end of each episode (one control step before the reset)
        "start_distance_m_median": float(d0.median()),
        "final_distance_m_median": float(d1.median()),
        "final_distance_over_start_median": float((d1 / d0.clamp_min(1e-6)).median()),
        "final_yaw_error_deg_median": math.degrees(float(y1.median())),
        "closer_than_start_pct": 100.0 * float((d1 < d0).float().mean()),
    }
    if disturb:
        d = torch.cat(disturbed)
        res["disturbed"] = int(d.sum())
        res["success_rate_disturbed"] = 100.0 * float(ok[d].float().mean()) if bool(d.any()) else None
    if int((outcome < 0).sum()):
        res["unfinished"] = int((outcome < 0).sum())
    ge = res["goal_error"]
    print(
        f"  {label:40s} success {res['success_rate']:5.1f} %  avg time "
        f"{'-' if res['avg_time_s'] is None else format(res['avg_time_s'], '.2f')} s  {res['outcomes']}"
        f"  ({res['seconds']} s)\n  {'':40s} median distance to target "
        f"{ge['start_distance_m_median']:.2f} -> {ge['final_distance_m_median']:.2f} m, "
        f"|yaw error| at the end {ge['final_yaw_error_deg_median']:.0f} deg",
        flush=True,
    )
    return res


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    try:
        device = resolve_device(a.device)
    except DeviceError as e:
        sys.exit(f"error: {e}")
    if a.episodes < 1:
        sys.exit("error: --episodes must be >= 1")
    torch.set_grad_enabled(False)
    controller = load_frozen_policy(a.controller, device)
    methods = {**ablation_paths(a.ablation_dirs), "helom": a.policy}
    results: dict = {
        "config": {
            "episodes": a.episodes,
            "seed": a.seed,
            "device": device,
            "episode_seconds": a.episode_seconds,
            "controller": str(a.controller),
            "policies": {k: str(v) for k, v in methods.items()},
        },
        "table_i": {},
    }
    out = a.out
    if out is None:
        base = a.policy if a.policy.is_dir() else a.policy.parent
        out = base / "eval_push.json"
    out.parent.mkdir(parents=True, exist_ok=True)

    def save(complete: bool = False) -> None:
        # After every method, so a run cut short (a time limit) keeps what it measured.
        results["complete"] = complete
        out.write_text(json.dumps(results, indent=2))

    print(f"Table I: {a.episodes} episodes per method on {device}")
    planners = {}
    for key in TABLE_I:
        if key not in methods:
            continue
        planners[key] = load_frozen_policy(methods[key], device)
        res = run_episodes(planners[key], controller, a.episodes, a, device, label=TABLE_I[key][0])
        name, p_sr, p_t = TABLE_I[key]
        results["table_i"][key] = {"method": name, **res, "paper_success_rate": p_sr, "paper_avg_time_s": p_t}
        save()

    helom = planners["helom"]
    if a.disturb:
        print("Robustness: mid-push disturbance (Fig. 5)")
        res = run_episodes(helom, controller, a.episodes, a, device, disturb=True, label="HeLoM, disturbed")
        results["disturb"] = {**res, "disturbance": DISTURB}
        save()
    if a.ood:
        print("Robustness: out-of-distribution objects")
        results["ood"] = {}
        for kind in a.ood:
            if kind != "irregular":
                r = OOD_RANGES[kind]
                res = run_episodes(
                    helom, controller, a.episodes, a, device, objects=r, label=f"HeLoM, {kind}"
                )
                results["ood"][kind] = {**res, "ranges": dataclasses.asdict(r)}
                save()
                continue
            folders = irregular_folders()
            per = [a.episodes // len(folders) + (i < a.episodes % len(folders)) for i in range(len(folders))]
            parts = {}
            for folder, k in zip(folders, per, strict=True):
                if k > 0:
                    parts[folder.name] = run_episodes(
                        helom,
                        controller,
                        k,
                        a,
                        device,
                        irregular=folder,
                        label=f"HeLoM, irregular {folder.name}",
                    )
            total = sum(p["episodes"] for p in parts.values())
            succ = sum(p["success_rate"] * p["episodes"] for p in parts.values()) / max(total, 1)
            results["ood"]["irregular"] = {"episodes": total, "success_rate": succ, "objects": parts}

    print()
    print(f"{'Method':40s} {'Success (%)':>11s} {'paper':>6s} {'Avg time (s)':>13s} {'paper':>6s}")
    for row in results["table_i"].values():
        t = "-" if row["avg_time_s"] is None else f"{row['avg_time_s']:.2f}"
        print(
            f"{row['method']:40s} {row['success_rate']:11.1f} {row['paper_success_rate']:6.1f} {t:>13s} "
            f"{row['paper_avg_time_s']:6.2f}"
        )
    if "disturb" in results:
        print(f"{'HeLoM, disturbed mid-push':40s} {results['disturb']['success_rate']:11.1f}")
    for kind, row in results.get("ood", {}).items():
        print(f"{'HeLoM, OOD ' + kind:40s} {row['success_rate']:11.1f}")

    save(complete=True)
    print(f"results: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
