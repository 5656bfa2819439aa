"""The one planner rollout loop of every push evaluation: Table I's episodes and the figures' traces.

`rollout` resets a `PlannerEnv` (then, optionally, scripts its worlds: `push_scenarios.setup_scenarios`)
and steps the planner for at most `steps` control steps. Every step writes what the evaluations need
into tensors preallocated on the env's device (`Rollout`): whether the episode ended, its outcome and
time, whether it has reached the success band, whether the disturbance was applied, the object's
distance and |yaw error| to its target in the state the step starts from (the step that ends an
episode also resets the world, so that is the episode's last readable state), and, for traces, the
full state and the front feet's contact flags. The loop runs under `torch.inference_mode()` and
copies to the host once, after the last step (`_to_host`); inside it the host only reads one flag
every `check_every` steps (has every world finished?) to stop early.

A world has finished at its first episode end, or `hold_steps` steps after it first entered the
success band (traces in the env's "hold" mode, where success does not end the episode). What happens
after that is simulated but never read.

`helom.eval.push_episodes.first_episodes` reduces a `Rollout` to each world's first episode (Table
I); `push_records` to one `PushRecord` trace per world (Figs. 3-5); `run_push` is the figures' call
(reset, scenarios, rollout, records).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
import torch
import warp as wp

from helom.eval.push_scenarios import Scenario, quat_yaw, setup_scenarios, wrap
from helom.eval.stats import Progress
from kernels.object_contacts import ObjectContactParts
from kernels.planner_outcome import OUTCOME_NAMES

CHECK_EVERY = 50
"""Control steps between the early-exit checks (each one host sync of a single flag)."""
END_WINDOW_S = 0.5
"""`Rollout.end_contact` covers the last this many seconds of each world's first episode."""
TILT = OUTCOME_NAMES.index("tilt")
TILT_ONSET_DEG = 10.0
"""`Rollout.onset_contact` is read when the object first tilts past this (the tilt reset is at 40)."""


@dataclass
class Rollout:
    """Per-step records of one batch of episodes (one row per control step run), on the host."""

    dt: float
    done: torch.Tensor
    """(S, n) bool: the episode ended on step i (the world was reset by it)."""
    outcome: torch.Tensor
    """(S, n) int32: the env's last outcome after step i (OUTCOME_NAMES; valid where done)."""
    end_time: torch.Tensor
    """(S, n) float: the ended episode's success time (s; -1 if it never succeeded) after step i (valid
    where done)."""
    reached: torch.Tensor
    """(S, n) bool: the episode has entered the success band by step i (the env's sticky flag)."""
    disturbed: torch.Tensor
    """(S, n) bool: the disturbance has been applied (the env's flag after step i)."""
    distance: torch.Tensor
    """(S, n) float: object-target distance (m) in the state step i starts from."""
    yaw_error: torch.Tensor
    """(S, n) float: |object-target yaw error| (rad) in the state step i starts from."""
    object_type: torch.Tensor
    """(n,) int32: each world's object type at the start (helom.objects BOX / CYLINDER)."""
    object_params: torch.Tensor
    """(n, 18) float: each world's packed object parameters at the start (OBJECT_PARAM_LAYOUT)."""
    object_size: torch.Tensor
    """(n, 3) float: each world's object extents at the start (irregular: bounding box)."""
    target: torch.Tensor
    """(n, 3) float: each world's first target (x, y, yaw; an ended episode's reset draws a new one)."""
    foot_contact_steps: torch.Tensor
    """(n, nfoot) float: control steps of each world's first episode after which that front foot
    (L1 = left, L2 = right) touched the object (the contact flags after a step; a reset zeroes them)."""
    geom_size: torch.Tensor | None = None
    """(nworld or 1, ngeom, 3) the model's geom sizes at the start (traces only: their renders)."""
    qpos: torch.Tensor | None = None
    """(S + 1, n, nq): row 0 the start, row i + 1 the state after step i (after the disturbance)."""
    contact: torch.Tensor | None = None
    """(S + 1, n, nfoot) front-foot / object contact flags after step i (row 0: zeros)."""
    pre_disturb_qpos: torch.Tensor | None = None
    """(S, n, nq): the state after step i before the disturbance (disturbed traces only)."""
    end_contact: torch.Tensor | None = None
    """(n, len(PARTS) + 2): over the last END_WINDOW_S of each world's first episode, 1 per robot part
    (kernels.object_contacts.PARTS) that touched the object, then the highest contact point (m) and the
    largest |z| of a contact normal (HEIGHT, NORMAL_Z); zeros where the first episode did not end."""
    onset_contact: torch.Tensor | None = None
    """(n, len(PARTS) + 2): the same over the END_WINDOW_S before the object first tilted past
    TILT_ONSET_DEG in the first episode (what started the tipping, before a tilted face biases the
    normals); the end window where it passed 40 in one step; zeros where it never tilted."""
    max_tilt_deg: torch.Tensor | None = None
    """(n,): the object's largest tilt from upright (deg) in each world's first episode, over the states
    after its steps before the one that ended it (a tilt episode's object passed the 40 deg reset on
    that last step, so read >= 40 for those): how close the others came to tipping."""

    @property
    def steps(self) -> int:
        return int(self.done.shape[0])


def console_progress(it: Iterable, total: int | None, desc: str) -> Iterator:
    """tqdm progress bar on stderr (plain iteration when tqdm is missing)."""
    try:
        from tqdm import tqdm
    except ImportError:
        yield from it
        return
    # disable=None: a bar on terminals only, not thousands of \r updates in a log file
    yield from tqdm(it, total=total, desc=desc, file=sys.stderr, leave=False, mininterval=1.0, disable=None)


def _to_host(tensors: dict[str, torch.Tensor | None]) -> dict[str, torch.Tensor | None]:
    """The rollout's one copy to the host (tests count the calls)."""
    return {k: None if v is None else v.cpu() for k, v in tensors.items()}


def _goal_error(env, qpos: torch.Tensor, out_dist: torch.Tensor, out_yaw: torch.Tensor) -> None:
    """Object-target distance and |yaw error| of every world, written into `out_dist` / `out_yaw`."""
    adr = env.object_qposadr
    xy = qpos[:, adr : adr + 2]
    out_dist.copy_(torch.linalg.vector_norm(xy - env.target_t[:, :2], dim=1))
    dyaw = torch.remainder(env.object_yaw() - env.target_t[:, 2] + math.pi, 2 * math.pi) - math.pi
    out_yaw.copy_(dyaw.abs())


def rollout(
    env,
    planner,
    steps: int,
    *,
    setup: Callable[[object], None] | None = None,
    disturb: dict | None = None,
    disturb_seed: int = 0,
    record_states: bool = False,
    hold_steps: int | None = None,
    watch: int | None = None,
    check_every: int = CHECK_EVERY,
    progress: Progress | None = None,
    desc: str = "push",
    action_std: torch.Tensor | None = None,
    action_seed: int = 0,
) -> Rollout:
    """Reset `env`, call `setup(env)` (scripted worlds), run `planner` for at most `steps` steps.

    planner: a frozen policy (`planner.module(obs, history)`, e.g. `load_frozen_policy`).
    disturb: {"fraction", "latest_step", "shift", "turn_deg"} (`push.DISTURB`) applies the Fig. 5
    disturbance (`PlannerEnv.disturb_midway`, seeded `disturb_seed`) once per world after a step.
    record_states: also record qpos and contacts every step (traces; (S + 1) * n * nq floats).
    hold_steps: a world also finishes this many steps after it first entered the success band.
    watch: only the first `watch` worlds need to finish for the early exit (the others are unused).
    action_std: (num_actions,) sample actions ~ N(planner mean, action_std^2) as PPO does in training
    (a diagnostic of the mean action, `push.action_std_of`; default the mean itself), seeded `action_seed`.
    """
    if steps < 1:
        raise ValueError(f"helom/eval/push_rollout.py rollout: steps must be >= 1, got {steps}")
    if check_every < 1:
        raise ValueError(f"helom/eval/push_rollout.py rollout: check_every must be >= 1, got {check_every}")
    n, dev = env.num_envs, env.device
    sim = env.core.sim
    turn = None if disturb is None else tuple(math.radians(x) for x in disturb["turn_deg"])
    with torch.inference_mode():
        env.reset()
        if setup is not None:
            setup(env)
        env.disturbed.zero_()  # arm the disturbance (the flag is not cleared by resets)
        obs = env.obs.obs_torch  # o_0^p (of the scripted state after `setup`)
        qpos_t = wp.to_torch(sim.d.qpos)
        nq = qpos_t.shape[1]
        b = {
            "done": torch.zeros((steps, n), dtype=torch.bool, device=dev),
            "outcome": torch.zeros((steps, n), dtype=torch.int32, device=dev),
            "end_time": torch.zeros((steps, n), device=dev),
            "reached": torch.zeros((steps, n), dtype=torch.bool, device=dev),
            "disturbed": torch.zeros((steps, n), dtype=torch.bool, device=dev),
            "distance": torch.zeros((steps, n), device=dev),
            "yaw_error": torch.zeros((steps, n), device=dev),
            "object_type": env.object_type_t.to(torch.int32).clone(),
            "object_params": env.object_params_t.clone(),
            "object_size": env.object_size_t.clone(),
            "target": env.target_t.clone(),
            "foot_contact_steps": torch.zeros((n, env.priv.nfoot), device=dev),
            "geom_size": wp.to_torch(sim.m.geom_size).clone() if record_states else None,
            "qpos": None,
            "contact": None,
            "pre_disturb_qpos": None,
        }
        contact_t = env.priv.contact_torch  # front-foot / object flags after each step
        in_first = torch.ones(n, dtype=torch.bool, device=dev)  # the world's first episode runs
        if record_states:
            b["qpos"] = torch.zeros((steps + 1, n, nq), device=dev)
            b["qpos"][0] = qpos_t
            b["contact"] = torch.zeros((steps + 1, n, contact_t.shape[1]), device=dev)
            if disturb is not None:
                b["pre_disturb_qpos"] = torch.zeros((steps, n, nq), device=dev)
        disturbed_t = wp.to_torch(env.disturbed)
        parts = ObjectContactParts(
            n,
            [sim.mjm.geom(g).name for g in range(sim.mjm.ngeom)],
            env.robot_geoms,
            env.object_geoms,
            sim.device,
        )
        parts_t = wp.to_torch(parts.out)
        window = torch.zeros((max(1, round(END_WINDOW_S / env.dt)), *parts_t.shape), device=dev)
        b["end_contact"] = torch.zeros_like(parts_t)
        b["onset_contact"] = torch.zeros_like(parts_t)
        onset_seen = torch.zeros(n, dtype=torch.bool, device=dev)
        max_cos = torch.ones(n, device=dev)  # cos of the largest tilt so far (the smallest cosine)
        cos_onset = math.cos(math.radians(TILT_ONSET_DEG))
        oq = env.object_qposadr + 3  # the object's (w, x, y, z)
        finished = torch.zeros(n, dtype=torch.bool, device=dev)
        first_reach = torch.full((n,), -1, dtype=torch.int64, device=dev)
        run = 0
        noise = None
        if action_std is not None:
            noise = torch.Generator(device=dev).manual_seed(int(action_seed))
            action_std = action_std.to(dev)
        loop: Iterable = range(steps)
        if progress is not None:
            loop = progress(loop, steps, desc)
        for i in loop:
            actions = planner.module(obs, obs[:, None])
            if noise is not None:
                actions = actions + action_std * torch.randn(actions.shape, generator=noise, device=dev)
            _goal_error(env, qpos_t, b["distance"][i], b["yaw_error"][i])
            obs_d, _, done, _ = env.step(actions)
            obs = obs_d["policy"]
            if b["pre_disturb_qpos"] is not None:
                b["pre_disturb_qpos"][i] = qpos_t
            if disturb is not None:
                env.disturb_midway(
                    seed=disturb_seed,
                    fraction=disturb["fraction"],
                    latest_step=disturb["latest_step"],
                    shift=tuple(disturb["shift"]),
                    turn=turn,
                )
            b["done"][i] = done
            b["foot_contact_steps"] += contact_t * in_first[:, None]  # how the planner pushes (issue 14)
            parts.compute(sim.d)  # what touched the object, and how high (why objects tip, issue 14)
            window[i % window.shape[0]] = parts_t
            recent = window.amax(0)
            ends = done & in_first
            b["end_contact"] = torch.where(ends[:, None], recent, b["end_contact"])
            cos_tilt = 1.0 - 2.0 * (qpos_t[:, oq + 1] ** 2 + qpos_t[:, oq + 2] ** 2)  # body z . world z
            onset = (
                in_first
                & ~onset_seen
                & ((~done & (cos_tilt < cos_onset)) | (ends & (env.last_outcome_t == TILT)))
            )
            b["onset_contact"] = torch.where(onset[:, None], recent, b["onset_contact"])
            onset_seen |= onset
            # after a done step qpos is the next episode's start: only the steps before it count
            max_cos = torch.where(in_first & ~done, torch.minimum(max_cos, cos_tilt), max_cos)
            in_first &= ~done
            b["outcome"][i] = env.last_outcome_t
            b["end_time"][i] = env.last_time_t
            b["reached"][i] = env.reached_t != 0
            b["disturbed"][i] = disturbed_t != 0
            if record_states:
                b["qpos"][i + 1] = qpos_t
                b["contact"][i + 1] = contact_t
            # finished: at the first episode end, or hold_steps after the first success (not ended)
            finished |= done
            if hold_steps is not None:
                new = (env.reached_t != 0) & ~finished & (first_reach < 0)
                first_reach = torch.where(new, i, first_reach)
                finished |= (first_reach >= 0) & (i - first_reach >= hold_steps)
            run = i + 1
            if run % check_every == 0 and bool(finished[:watch].all()):
                break
        for k in ("done", "outcome", "end_time", "reached", "disturbed", "distance", "yaw_error"):
            b[k] = b[k][:run]
        b["max_tilt_deg"] = torch.rad2deg(torch.arccos(max_cos.clamp(-1.0, 1.0)))
        if record_states:
            b["qpos"], b["contact"] = b["qpos"][: run + 1], b["contact"][: run + 1]
            if b["pre_disturb_qpos"] is not None:
                b["pre_disturb_qpos"] = b["pre_disturb_qpos"][:run]
        host = _to_host(b)
    return Rollout(dt=float(env.dt), **host)


# ------------------------------------------------------------------------------------------------
# Figs. 3-5: one trace per world


@dataclass
class PushRecord:
    """One world's rollout at the control rate: states 0..T (row 0 = the scripted start)."""

    scenario: Scenario
    dt: float
    qpos: np.ndarray
    """(T + 1, nq)."""
    contact: np.ndarray
    """(T + 1, 2) front-foot (L1 = left front, L2 = right front) / object contact after each step."""
    target: np.ndarray
    """(3,) x, y, yaw of the target (world)."""
    object_type: int
    object_size: np.ndarray
    """(3,) full extents (irregular: bounding box)."""
    base_qposadr: int
    object_qposadr: int
    geom_size: np.ndarray | None
    """(ngeom, 3) this world's geom sizes for rendering (None: the model's)."""
    success_step: int = -1
    """First state index inside the success band (d < 0.05 m and yaw error < 5 deg), -1 if none."""
    disturb_step: int = -1
    """State index right after the mid-push disturbance, -1 if none."""
    pre_disturb_qpos: np.ndarray | None = None
    end: str = "budget"
    """success (plus the hold), timeout, tilt, fall, or budget (the figure's step budget ran out)."""
    extras: dict = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.qpos.shape[0]) * self.dt

    @property
    def base_xy(self) -> np.ndarray:
        return self.qpos[:, self.base_qposadr : self.base_qposadr + 2]

    @property
    def base_yaw(self) -> np.ndarray:
        return quat_yaw(self.qpos[:, self.base_qposadr + 3 : self.base_qposadr + 7])

    @property
    def object_xy(self) -> np.ndarray:
        return self.qpos[:, self.object_qposadr : self.object_qposadr + 2]

    @property
    def object_yaw(self) -> np.ndarray:
        return quat_yaw(self.qpos[:, self.object_qposadr + 3 : self.object_qposadr + 7])

    @property
    def distance(self) -> np.ndarray:
        return np.linalg.norm(self.object_xy - self.target[:2], axis=1)

    @property
    def yaw_error(self) -> np.ndarray:
        """|target yaw - object yaw| (rad), wrapped."""
        return np.abs(wrap(self.target[2] - self.object_yaw))

    def summary(self) -> dict:
        t = self.time
        return {
            "scenario": self.scenario.name,
            "title": self.scenario.title,
            "description": self.scenario.describe(),
            "end": self.end,
            "success": self.success_step >= 0,
            "success_time_s": None if self.success_step < 0 else float(t[self.success_step]),
            "recorded_s": float(t[-1]),
            "start_distance_m": float(self.distance[0]),
            "final_distance_m": float(self.distance[-1]),
            "start_yaw_error_deg": float(np.degrees(self.yaw_error[0])),
            "final_yaw_error_deg": float(np.degrees(self.yaw_error[-1])),
            "disturb_time_s": None if self.disturb_step < 0 else float(t[self.disturb_step]),
            "contact_fraction": [float(c) for c in self.contact[1:].mean(0)]
            if len(self.contact) > 1
            else [0, 0],
        }


def _first(mask: np.ndarray, upto: int) -> int:
    """First index < upto where `mask` is True, -1 if none."""
    hit = np.flatnonzero(mask[:upto])
    return int(hit[0]) if hit.size else -1


def trace_end(done: np.ndarray, reached: np.ndarray, hold_steps: int) -> tuple[int, int, int]:
    """(steps recorded, first success step or -1, first episode end step or -1) of one world.

    A world records the state after each step until its episode ends (that step's state is the next
    episode's reset, so it is left out) or `hold_steps` steps after the first step that ends inside the
    success band (included), whichever comes first; else every step of the rollout."""
    total = done.shape[0]
    d = _first(done, total)
    limit = total if d < 0 else d  # steps whose state belongs to the first episode
    s = _first(reached, limit)
    if s >= 0 and s + hold_steps < limit:
        return s + hold_steps + 1, s, d
    return limit, s, d


def push_records(env, r: Rollout, scenarios: list[Scenario], hold_steps: int) -> list[PushRecord]:
    """One `PushRecord` per world of a `rollout(..., record_states=True)` over `scenarios`."""
    from helom.envs.planner import OUTCOME_NAMES

    if r.qpos is None:
        raise ValueError("helom/eval/push_rollout.py push_records: the rollout has no states")
    geom_size = r.geom_size.numpy()
    size = r.object_size.numpy().astype(np.float64)
    target = r.target.numpy().astype(np.float64)
    types = r.object_type.numpy()
    qpos = r.qpos.numpy().astype(np.float64)
    contact = r.contact.numpy().astype(np.float64)
    contact[0] = 0.0
    done, reached, disturbed = r.done.numpy(), r.reached.numpy(), r.disturbed.numpy()
    outcome = r.outcome.numpy()
    recs = []
    for w, s in enumerate(scenarios):
        k, first_success, first_end = trace_end(done[:, w], reached[:, w], hold_steps)
        rec = PushRecord(
            scenario=s,
            dt=env.dt,
            qpos=qpos[: k + 1, w],
            contact=contact[: k + 1, w],
            target=target[w],
            object_type=int(types[w]),
            object_size=size[w],
            base_qposadr=env.core.base_qposadr,
            object_qposadr=env.object_qposadr,
            geom_size=geom_size[w % geom_size.shape[0]].astype(np.float64) if env.primitive else None,
        )
        if first_success >= 0:
            rec.success_step = first_success + 1
        if first_success >= 0 and (first_end < 0 or first_success + hold_steps < first_end):
            rec.end = "success"  # held for hold_steps, or until the budget ran out
        elif first_end >= 0:
            rec.end = OUTCOME_NAMES[int(outcome[first_end, w])]
        j = _first(disturbed[:, w], k)
        if j >= 0:
            rec.disturb_step = j + 1
            if r.pre_disturb_qpos is not None:
                rec.pre_disturb_qpos = r.pre_disturb_qpos[j, w].numpy().astype(np.float64)
        recs.append(rec)
    return recs


def run_push(
    env,
    planner,
    scenarios: list[Scenario],
    seconds: float,
    *,
    hold_after_success: float = 1.0,
    disturb: dict | None = None,
    disturb_seed: int = 0,
    progress_bar: bool = True,
    desc: str = "push",
) -> list[PushRecord]:
    """Reset `env`, set up `scenarios` (one per world), run the planner; one `PushRecord` per world.

    Each world is recorded until its first success plus `hold_after_success`, its episode end (tilt,
    fall, 25 s) or `seconds`, whichever comes first. disturb: as `rollout` (`push.DISTURB`).
    """
    steps = min(int(round(seconds / env.dt)), env.max_episode_length)
    hold = int(round(hold_after_success / env.dt))
    r = rollout(
        env,
        planner,
        steps,
        setup=lambda e: setup_scenarios(e, scenarios),
        disturb=disturb,
        disturb_seed=disturb_seed,
        record_states=True,
        hold_steps=hold,
        progress=console_progress if progress_bar else None,
        desc=desc,
    )
    return push_records(env, r, scenarios, hold)
