"""Planner evaluation as in the paper's Table I, and its robustness tests (Fig. 5, out-of-distribution).

Each method runs `episodes` randomized episodes under the training distributions (paper IV-A): the
object table, ground friction U(0.3, 1.0), robot and object poses as in training, targets from the
full curriculum range (no curriculum), Table IV randomization of the robot. An episode succeeds when
the object is within 0.05 m and 5 deg of the target before 25 s; the average completion time is over
the successful episodes. Every method sees the same episodes (same seed, same world layout): the
episodes run in batches of `num_envs` worlds, each batch a fresh reset of the same env, and only each
world's first episode counts (`push_episodes.first_episodes`).

Robustness (HeLoM policy only): `DISTURB` (the object is pushed sideways, perpendicular to its path
to the target, by U(0.2, 0.4) m and turned by +-U(20, 45) deg once, when it has covered 40 % of its
start distance or at 8 s, whichever comes first: the human disturbance of Fig. 5 as a scripted test),
`OOD_RANGES` (heavy and large objects) and the cached irregular objects (`irregular_folders`).

`evaluate_episodes` is one method on one distribution; `evaluate` is the whole Table I run of
scripts/eval_push.py (methods, disturbance, OOD), saving after every method.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import torch

from helom import ASSETS, repo_relative
from helom.eval.push_episodes import FirstEpisodes, first_episodes
from helom.eval.push_report import print_method, print_table
from helom.eval.push_rollout import rollout
from helom.eval.push_summaries import (
    contact_summary,
    end_contact_summary,
    per_object,
    timeout_goal_error,
)
from helom.objects import ObjectRanges

TABLE_I = {  # key: (row name, paper success rate %, paper average time s)
    "no_curriculum": ("HeLoM w/o curriculum", 49.3, 21.4),
    "no_turn_reward": ("HeLoM w/o Key reward", 63.7, 18.31),
    "no_phase_weights": ("HeLoM w/o lambda_turn & lambda_push", 76.5, 16.9),
    "no_smoothness": ("HeLoM w/o smoothness loss", 89.6, 17.2),
    "helom": ("HeLoM", 95.6, 12.5),
}
"""Paper Table I (1000 simulated episodes). Its text gives 20 % for w/o curriculum, the table 49.3 %."""
ABLATIONS = tuple(k for k in TABLE_I if k != "helom")
VARIANTS = {
    "tilt_penalty": "HeLoM + tilt penalty",
    "tilt_penalty_no_entropy_bonus": "HeLoM + tilt penalty, no entropy bonus",
    "tilt_penalty_no_entropy_bonus_disturb": "HeLoM + tilt penalty, no entropy bonus, disturbed training",
}
"""Named variants beyond the paper (a change of method beside HeLoM's reference run; its checkpoint
README says what changed and why): Table I lists each below the paper's rows when its checkpoint is
there, with no paper value."""


def run_label(run: str) -> str:
    """Table I's name for the planner of run folder `run` (assets/checkpoints/<run>, /tmp/runs/<run>):
    HeLoM for `planner`, an ablation's or a variant's for `planner_<ablation>` / `planner_<variant>`,
    else the folder name. The GPU scripts' evaluations name their rows with it
    (scripts/device/eval_planner.sh, pick_planner.sh)."""
    if run == "planner":
        return TABLE_I["helom"][0]
    key = run.removeprefix("planner_")
    if key in ABLATIONS:
        return TABLE_I[key][0]
    return VARIANTS.get(key, run)


def paper_numbers(label: str) -> tuple[float, float]:
    """The paper's (success %, average time s) for the planner evaluated under `label`: the Table I row
    of that name (an ablation evaluated on its own), else HeLoM's, the target a variant is held to."""
    for name, p_sr, p_t in TABLE_I.values():
        if name == label:
            return p_sr, p_t
    return TABLE_I["helom"][1:]


TEST_SEED = 2024
"""Table I's episodes (scripts/eval_push.py --seed)."""
REPORTED_SEEDS = (TEST_SEED, 2025, 2026)
"""The seeds whose Table I passes the checkpoint READMEs report."""
VALIDATION_SEED = 7
"""The episodes that choose among a run's policy snapshots (scripts/push_vs_time.py), never one of the
reported seeds: a snapshot picked on Table I's own episodes would carry its luck into the table."""

OOD_RANGES = {
    "heavy": ObjectRanges(mass=(15.0, 25.0)),
    "large": ObjectRanges(length=(0.5, 0.7), width=(0.5, 0.6), height=(0.6, 0.75)),
}
"""Out-of-distribution object ranges (training: mass U(5, 15) kg; length 0.3-0.5, width 0.25-0.5,
height 0.45-0.6 m)."""
DISTURB = {"fraction": 0.6, "latest_step": 400, "shift": (0.2, 0.4), "turn_deg": (20.0, 45.0)}
"""The Fig. 5 disturbance (`PlannerEnv.disturb_midway`): once, when the object's distance to the
target is down to `fraction` of its start distance or at `latest_step`; shift (m) and turn (deg). The
object lands clear of the robot (helom/envs/planner/disturb.py: since 2026-12-24; results before that
counted the solver throwing an overlapped object over as the planner's tilts)."""
OOD_KINDS = ("heavy", "large", "irregular")


class NoIrregularObjects(FileNotFoundError):
    """No cached irregular object under assets/objects (scripts/make_objects.py makes them)."""


def irregular_folders() -> list[Path]:
    """The cached coacd objects: those of assets/objects/set_n6_seed0.json, else every cached folder."""
    root = ASSETS / "objects"
    index = root / "set_n6_seed0.json"
    if index.is_file():
        folders = [root / o["name"] for o in json.loads(index.read_text())["objects"]]
    else:
        folders = sorted(p.parent for p in root.glob("*/manifest.json"))
    folders = [f for f in folders if (f / "manifest.json").is_file()]
    if not folders:
        raise NoIrregularObjects(
            f"--ood irregular: no cached objects under {root} (run scripts/make_objects.py)"
        )
    return folders


def ablation_paths(items: Sequence[str]) -> dict[str, Path]:
    """KEY=PATH (or PATH whose folder names hold one key) -> {key: path}; ValueError on a bad item."""
    out: dict[str, Path] = {}
    keys = list(ABLATIONS)
    for item in items:
        if "=" in item:
            key, path = item.split("=", 1)
        else:
            found = [k for k in keys if any(k in part for part in Path(item).absolute().parts)]
            if len(found) != 1:
                raise ValueError(f"--ablation-dirs {item}: name no key of {keys}; write KEY=PATH")
            key, path = found[0], item
        if key not in keys:
            raise ValueError(f"--ablation-dirs {item}: unknown key {key!r}, expected one of {keys}")
        out[key] = Path(path)
    return out


def make_env(
    controller,
    num_envs: int,
    device: str,
    seed: int,
    episode_seconds: float,
    friction_combine: str,
    objects: ObjectRanges | None = None,
    irregular: Path | None = None,
):
    """The Table I env: training distributions, no curriculum, episodes end at the first success."""
    from helom.envs.planner import PlannerEnv, PlannerEnvConfig
    from kernels.planner_rewards import PlannerTerminationConfig

    cfg = PlannerEnvConfig(
        num_envs=num_envs,
        device=device,
        seed=seed,
        use_curriculum=False,
        end_on_success=True,
        log_stats=False,
        stagger_episodes=False,
        objects=objects or ObjectRanges(),
        irregular_object=None if irregular is None else str(irregular),
        termination=PlannerTerminationConfig(episode_length_s=episode_seconds),
        friction_combine=friction_combine,
    )
    return PlannerEnv(cfg, controller)


def _cat(parts: list[FirstEpisodes]) -> FirstEpisodes:
    def cat(name: str) -> torch.Tensor | None:
        xs = [getattr(p, name) for p in parts]
        return None if any(x is None for x in xs) else torch.cat(xs)

    return FirstEpisodes(**{f.name: cat(f.name) for f in dataclasses.fields(FirstEpisodes)})


def _head(x: torch.Tensor | None, n: int) -> torch.Tensor | None:
    return None if x is None else x[:n]


def evaluate_episodes(
    planner,
    controller,
    episodes: int,
    *,
    device: str,
    seed: int = TEST_SEED,
    num_envs: int | None = None,
    episode_seconds: float = 25.0,
    friction_combine: str | None = None,
    objects: ObjectRanges | None = None,
    irregular: Path | None = None,
    disturb: bool = False,
    label: str = "",
    verbose: bool = True,
    action_std: torch.Tensor | None = None,
) -> dict:
    """`episodes` first episodes of fresh worlds (batches of `num_envs`, default all at once): outcome
    counts, success rate, mean time of the successes, where the objects ended, per-object success,
    front-foot contact with the object.

    friction_combine: the object-ground friction rule, default the planner's training setting.
    action_std: sample the planner's actions around its mean with this std, as in training
    (`action_std_of`); the results then say so ("action_std")."""
    from helom.envs.planner import OUTCOME_NAMES, OUTCOME_SUCCESS, trained_friction_combine

    if episodes < 1:
        raise ValueError(f"helom/eval/push.py evaluate_episodes: episodes must be >= 1, got {episodes}")
    n_env = min(episodes, num_envs or episodes)
    combine = friction_combine or trained_friction_combine(planner)
    env = make_env(controller, n_env, device, seed, episode_seconds, combine, objects, irregular)
    parts: list[FirstEpisodes] = []
    remaining, rnd, t0 = episodes, 0, time.perf_counter()
    while remaining > 0:
        n = min(n_env, remaining)
        r = rollout(
            env,
            planner,
            env.max_episode_length + 1,
            disturb=DISTURB if disturb else None,
            disturb_seed=seed * 1000 + rnd,
            watch=n,
            action_std=action_std,
            action_seed=seed * 1000 + rnd,
        )
        ep = first_episodes(r)
        parts.append(FirstEpisodes(**{f.name: _head(getattr(ep, f.name), n) for f in dataclasses.fields(ep)}))
        remaining -= n
        rnd += 1
    ep = _cat(parts)
    outcome, t = ep.outcome, ep.time
    ok = outcome == OUTCOME_SUCCESS
    res = {
        "episodes": int(outcome.numel()),
        "success_rate": 100.0 * float(ok.float().mean()),
        "avg_time_s": float(t[ok].mean()) if bool(ok.any()) else None,
        "outcomes": {name: int((outcome == code).sum()) for code, name in enumerate(OUTCOME_NAMES)},
        "seconds": round(time.perf_counter() - t0, 1),
        "friction_combine": combine,
    }
    if action_std is not None:
        res["action_std"] = [round(float(x), 6) for x in action_std]
    d0, d1, y1 = ep.start_distance, ep.final_distance, ep.final_yaw_error
    res["goal_error"] = {  # at the end of each episode (one control step before the reset)
        "start_distance_m_median": float(d0.median()),
        "final_distance_m_median": float(d1.median()),
        "final_distance_over_start_median": float((d1 / d0.clamp_min(1e-6)).median()),
        "final_yaw_error_deg_median": math.degrees(float(y1.median())),
        "closer_than_start_pct": 100.0 * float((d1 < d0).float().mean()),
    }
    res["goal_error"]["timeout"] = timeout_goal_error(ep, env.cfg.termination)
    if disturb:
        d = ep.disturbed
        res["disturbed"] = int(d.sum())
        res["success_rate_disturbed"] = 100.0 * float(ok[d].float().mean()) if bool(d.any()) else None
    if int((outcome < 0).sum()):
        res["unfinished"] = int((outcome < 0).sum())
    res["per_object"] = per_object(ep, env.primitive)
    res["front_foot_contact"] = contact_summary(ep)
    res["end_contact"] = end_contact_summary(ep)
    if verbose:
        print_method(label, res)
    return res


def action_std_of(checkpoint: Path, num_actions: int) -> torch.Tensor:
    """The action noise std of a training checkpoint (model_<it>.pt or model_light.pt: the actor's
    state-independent log-std, what PPO samples with); ValueError naming the file when it holds none
    or one of another size (checkpoint_io.CheckpointError, a ValueError, when it is no checkpoint)."""
    from helom.rl.checkpoint_io import load_checkpoint

    ck = load_checkpoint(checkpoint, "a training checkpoint (model_<it>.pt or model_light.pt)")
    try:
        log_std = ck["alg"]["actor_critic"]["actor.log_std"]
    except (KeyError, TypeError):
        raise ValueError(
            f"{checkpoint}: not a training checkpoint (no alg.actor_critic['actor.log_std'])"
        ) from None
    if log_std.shape != (num_actions,):
        raise ValueError(
            f"{checkpoint}: actor.log_std has shape {tuple(log_std.shape)}, the planner {num_actions} actions"
        )
    return log_std.float().exp()


def evaluate(
    policies: Mapping[str, Path],
    controller_path: Path | None,
    *,
    episodes: int,
    device: str,
    seed: int = TEST_SEED,
    num_envs: int | None = None,
    episode_seconds: float = 25.0,
    friction_combine: str | None = None,
    disturb: bool = False,
    ood: Sequence[str] = (),
    save: Callable[[dict, bool], None] | None = None,
    label: str | None = None,
    action_std_from: Path | None = None,
) -> dict:
    """Table I over `policies` ({TABLE_I key: policy path}, "helom" required), then the robustness
    tests on HeLoM's planner. Every planner runs with `controller_path`, or when None with the
    controller it was trained on (its sidecar). `label` names the "helom" planner's rows (default
    TABLE_I's "HeLoM"): a named variant evaluated in HeLoM's place keeps its own name in the table
    and the JSON, beside the paper's HeLoM numbers. `save(results, complete)` runs after every method
    (a run cut short keeps what it measured) and at the end. Returns the results (scripts/eval_push.py's
    JSON). `action_std_from`: a training checkpoint of the "helom" planner (model_<it>.pt or
    model_light.pt); its planner's actions are then sampled with the checkpoint's action noise
    (`action_std_of`), as in training, in every test of it (a diagnostic: the table's rows are the mean
    action's)."""
    from helom.envs.planner import trained_controller
    from helom.envs.planner_train import load_frozen_policy

    if "helom" not in policies:
        raise ValueError("helom/eval/push.py evaluate: policies needs the 'helom' planner")
    unknown = sorted(set(policies) - set(TABLE_I))
    if unknown:
        raise ValueError(f"helom/eval/push.py evaluate: unknown methods {unknown}, expected {list(TABLE_I)}")
    bad = sorted(set(ood) - set(OOD_KINDS))
    if bad:
        raise ValueError(f"helom/eval/push.py evaluate: unknown --ood kinds {bad}, expected {OOD_KINDS}")
    save = save or (lambda results, complete: None)
    planners = {k: load_frozen_policy(policies[k], device, "planner") for k in TABLE_I if k in policies}
    paths = {}
    for key, planner in planners.items():
        paths[key] = controller_path or trained_controller(planner)
        if paths[key] is None:
            raise ValueError(
                f"helom/eval/push.py evaluate: {policies[key]}: its sidecar names no controller that is here "
                "(env.controller.source); pass the controller it was trained on (--controller)"
            )
    std = None
    if action_std_from is not None:  # the rows name the sampling: they are not Table I's mean-action rows
        std = action_std_of(action_std_from, planners["helom"].num_actions)
        label = f"{label or TABLE_I['helom'][0]}, sampled actions"
    loaded = {p: load_frozen_policy(p, device, "controller") for p in set(paths.values())}
    controllers = {key: loaded[p] for key, p in paths.items()}
    results: dict = {
        "config": {
            "episodes": episodes,
            "seed": seed,
            "device": device,
            "episode_seconds": episode_seconds,
            "controller": repo_relative(paths["helom"]),
            "controllers": {k: repo_relative(v) for k, v in paths.items()},
            "policies": {k: repo_relative(v) for k, v in policies.items()},
            "label": label or TABLE_I["helom"][0],
            "action_std_from": None if action_std_from is None else str(action_std_from),
        },
        "table_i": {},
    }
    common = {
        "device": device,
        "seed": seed,
        "num_envs": num_envs,
        "episode_seconds": episode_seconds,
        "friction_combine": friction_combine,
    }
    helom_kw = {**common, "action_std": std}  # the "helom" planner's tests: sampled with --action-std-from
    print(f"Table I: {episodes} episodes per method on {device}")
    for key, (name, p_sr, p_t) in TABLE_I.items():
        if key not in policies:
            continue
        if key == "helom":
            name = label or name
            p_sr, p_t = paper_numbers(name)
        kw = helom_kw if key == "helom" else common
        res = evaluate_episodes(planners[key], controllers[key], episodes, label=name, **kw)
        results["table_i"][key] = {"method": name, **res, "paper_success_rate": p_sr, "paper_avg_time_s": p_t}
        save(results, False)

    helom, controller = planners["helom"], controllers["helom"]
    hl = results["config"]["label"]
    if disturb:
        print("Robustness: mid-push disturbance (Fig. 5)")
        res = evaluate_episodes(
            helom, controller, episodes, disturb=True, label=f"{hl}, disturbed", **helom_kw
        )
        results["disturb"] = {**res, "disturbance": DISTURB}
        save(results, False)
    if ood:
        print("Robustness: out-of-distribution objects")
        results["ood"] = {}
    for kind in ood:
        if kind != "irregular":
            r = OOD_RANGES[kind]
            res = evaluate_episodes(helom, controller, episodes, objects=r, label=f"{hl}, {kind}", **helom_kw)
            results["ood"][kind] = {**res, "ranges": dataclasses.asdict(r)}
            save(results, False)
            continue
        folders = irregular_folders()
        per = [episodes // len(folders) + (i < episodes % len(folders)) for i in range(len(folders))]
        parts = {}
        for folder, k in zip(folders, per, strict=True):
            if k > 0:
                parts[folder.name] = evaluate_episodes(
                    helom, controller, k, irregular=folder, label=f"{hl}, irregular {folder.name}", **helom_kw
                )
        total = sum(p["episodes"] for p in parts.values())
        succ = sum(p["success_rate"] * p["episodes"] for p in parts.values()) / max(total, 1)
        results["ood"]["irregular"] = {"episodes": total, "success_rate": succ, "objects": parts}

    print()
    print_table(results)
    save(results, True)
    return results
