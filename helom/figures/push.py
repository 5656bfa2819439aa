"""Scripted push scenarios on the batched PlannerEnv, and recorded rollouts of them (Figs. 3-5).

A `Scenario` fixes what the training distribution draws at random: the object (box, cylinder or a
cached irregular coacd object; size, mass, COM, frictions), the robot's heading, and the target as a
displacement (dx, dy, dyaw) in the robot's initial frame. `setup_scenarios` runs after
`PlannerEnv.reset()` and overwrites, per world, the object's model fields exactly as the env's own
reset would (`object_batch_arrays` -> `apply_object_batch`, the packed x_t^p row), the robot and
object poses (object in front of the robot, `gap` beyond its front-most point, as `place_episode`)
and the target, then refreshes the planner reward's start distance and the observations. The robot
keeps its nominal parameters (the figure envs switch the Table IV randomization off).

`run_push` drives the planner and records each world's states until its first success plus a
short hold, its episode end (tilt, fall, 25 s) or the figure's step budget, whichever comes first.
The figure envs run in the training "hold" mode (the episode goes on after the first success) so
the last recorded state is the real final state and not the next episode's reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

BOX_SHAPE, CYLINDER_SHAPE, IRREGULAR_SHAPE = "box", "cylinder", "irregular"


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    shape: str = BOX_SHAPE
    size: tuple[float, float, float] = (0.40, 0.35, 0.50)
    """Full extents (m); a cylinder is (diameter, diameter, height). Irregular: from its manifest."""
    mass: float = 8.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """COM offset in the object frame (m); training range U(-0.05, 0.05) per axis."""
    friction: float = 0.6
    ground_friction: float = 0.8
    target: tuple[float, float, float] = (1.0, 0.0, 0.0)
    """Object displacement in the robot's initial frame: forward (m), left (m), yaw change (deg)."""
    object_yaw: float = 0.0
    """Object yaw relative to the robot's heading (deg)."""
    robot_yaw: float = 0.0
    """Robot heading in the world (deg)."""
    gap: float = 0.10
    """Free gap between the robot's front-most point and the object's near side (m)."""
    lateral: float = 0.0
    """Object centre left of the robot's heading line (m)."""
    irregular: str | None = None
    """Folder of a cached irregular object (shape == 'irregular')."""
    notes: str = ""

    def describe(self) -> str:
        dx, dy, dyaw = self.target
        if self.shape == IRREGULAR_SHAPE:
            obj = f"irregular {Path(self.irregular or '').name[:12]}"
        else:
            obj = f"{'x'.join(f'{v:.2f}' for v in self.size)} m, {self.mass:g} kg"
        com = f", COM {tuple(round(c, 3) for c in self.com)}" if any(self.com) else ""
        return f"{obj}{com}; target ({dx:+.1f}, {dy:+.1f}) m, {dyaw:+.0f} deg"


FIG3_SCENARIO = Scenario(
    "fig3_push",
    "box, push with a turn",
    target=(1.0, 0.5, 45.0),
    notes="one complete push: forward-left displacement with a 45 deg turn",
)
FIG5_SCENARIO = Scenario(
    "fig5_disturbance",
    "box, disturbed mid-push",
    target=(1.5, 0.0, 0.0),
    notes="the object is shifted and turned once on its way (scripts/eval_push.py DISTURB)",
)


def fig4_scenarios(irregular_folder: Path | None) -> list[Scenario]:
    """The Fig. 4-like grid: box and cylinder, forward / lateral / backward pushes, shifted COM, a
    heavy and large out-of-distribution box, an irregular object (when one is cached)."""
    out = [
        Scenario("box_forward", "box, forward push", target=(1.0, 0.0, 0.0)),
        Scenario(
            "cylinder_forward", "cylinder, forward push", shape=CYLINDER_SHAPE, size=(0.35, 0.35, 0.5),
            mass=6.0, target=(1.0, 0.3, 0.0),
        ),
        Scenario("box_lateral", "box, lateral push", target=(0.2, 1.0, 30.0)),
        Scenario(
            "cylinder_lateral", "cylinder, lateral push", shape=CYLINDER_SHAPE, size=(0.40, 0.40, 0.55),
            mass=10.0, target=(0.2, -1.0, 0.0),
        ),
        Scenario("box_backward", "box, backward push", target=(-1.0, 0.0, 0.0)),
        Scenario(
            "box_shifted_com", "box, shifted COM (corner)", size=(0.45, 0.40, 0.55), mass=10.0,
            com=(0.05, 0.05, -0.05), target=(1.0, 0.5, 30.0),
            notes="COM at the corner of the training range (U(-0.05, 0.05) m per axis)",
        ),
        Scenario(
            "box_heavy_ood", "heavy, large box (OOD)", size=(0.60, 0.55, 0.65), mass=20.0,
            target=(1.0, 0.0, 0.0),
            notes="mass 20 kg and size beyond the training table (5-15 kg; 0.3-0.5 x 0.25-0.5 x 0.45-0.6 m)",
        ),
    ]  # fmt: skip
    if irregular_folder is not None:
        out.append(
            Scenario(
                "irregular", "irregular object", shape=IRREGULAR_SHAPE, target=(0.8, 0.3, 20.0),
                irregular=str(irregular_folder), friction=0.6,
            )
        )  # fmt: skip
    return out


# ------------------------------------------------------------------------------------------------
# Env + scenario set-up


def make_env(
    controller, n: int, device: str, seed: int, irregular: str | None = None, friction_combine: str = "max"
):
    """A PlannerEnv for figure rollouts: no curriculum, hold mode, nominal robot (no Table IV draws)."""
    from helom.envs.controller import ControllerEnvConfig
    from helom.envs.planner import PlannerEnv, PlannerEnvConfig

    cfg = PlannerEnvConfig(
        num_envs=n,
        device=device,
        seed=seed,
        controller=replace(ControllerEnvConfig(), domain_rand=False),
        use_curriculum=False,
        end_on_success=False,
        log_stats=False,
        irregular_object=irregular,
        friction_combine=friction_combine,
    )
    return PlannerEnv(cfg, controller)


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])


def _extent_along(shape: str, half: np.ndarray, rel_yaw: float) -> float:
    """Support of the object's footprint along a direction at `rel_yaw` from its x axis."""
    if shape == CYLINDER_SHAPE:
        return float(half[1])
    return float(abs(half[0] * math.cos(rel_yaw)) + abs(half[1] * math.sin(rel_yaw)))


def setup_scenarios(env, scenarios: list[Scenario]) -> None:
    """Overwrite world k of a freshly reset `env` with scenarios[k] (module doc)."""
    import warp as wp

    from helom.objects import BOX, CYLINDER, ObjectParams, apply_object_batch, object_batch_arrays
    from helom.objects.params import shape_inertia
    from kernels.planner_obs import pack_object_params

    n = env.num_envs
    if len(scenarios) != n:
        raise ValueError(f"setup_scenarios: {len(scenarios)} scenarios for {n} worlds")
    shapes = {s.shape for s in scenarios}
    if env.primitive and IRREGULAR_SHAPE in shapes:
        raise ValueError("setup_scenarios: irregular scenarios need an env built with irregular_object")
    if not env.primitive and shapes != {IRREGULAR_SHAPE}:
        raise ValueError("setup_scenarios: an irregular-object env takes irregular scenarios only")
    sim = env.core.sim
    mjm = sim.mjm
    if env.primitive:
        types = np.array([CYLINDER if s.shape == CYLINDER_SHAPE else BOX for s in scenarios], np.int32)
        size = np.array([s.size for s in scenarios], np.float64)
        size[types == CYLINDER, 0] = size[types == CYLINDER, 1]
        mass = np.array([s.mass for s in scenarios], np.float64)
        com = np.array([s.com for s in scenarios], np.float64)
        friction = np.array([s.friction for s in scenarios], np.float64)
        params = ObjectParams(
            type=types,
            size=size,
            mass=mass,
            friction=friction,
            ground_friction=np.array([s.ground_friction for s in scenarios], np.float64),
            com_offset=com,
            inertia=shape_inertia(types, mass, size),
            restitution=np.zeros(n),
        )
        arrays = object_batch_arrays(
            params,
            mjm,
            env.object_body,
            env.box_geom,
            env.cylinder_geom,
            env.ground_geom,
            friction_average=bool(env.friction_average),
        )
        apply_object_batch(sim.m, arrays)
        env.object_type.assign(types)
        env.object_size.assign(size.astype(np.float32))
        env.object_params.assign(
            pack_object_params(size, mass, com, params.inertia, params.restitution, friction)
        )
    size = env.object_size.numpy().astype(np.float64)

    qpos = sim.d.qpos.numpy()
    qvel = sim.d.qvel.numpy()
    target = np.zeros((n, 3), np.float32)
    bq, oq = env.core.base_qposadr, env.object_qposadr
    bv, ov = env.core.base_dofadr, env.object_dofadr
    for w, s in enumerate(scenarios):
        ryaw = math.radians(s.robot_yaw)
        oyaw = ryaw + math.radians(s.object_yaw)
        fwd = np.array([math.cos(ryaw), math.sin(ryaw)])
        left = np.array([-fwd[1], fwd[0]])
        half = 0.5 * size[w]
        dist = env.front_reach + _extent_along(s.shape, half, math.radians(-s.object_yaw)) + s.gap
        robot_xy = np.zeros(2)
        obj_xy = robot_xy + dist * fwd + s.lateral * left
        qpos[w, bq : bq + 2] = robot_xy
        qpos[w, bq + 3 : bq + 7] = _yaw_quat(ryaw)
        qpos[w, oq : oq + 2] = obj_xy
        qpos[w, oq + 2] = half[2] + env.cfg.drop_height
        qpos[w, oq + 3 : oq + 7] = _yaw_quat(oyaw)
        qvel[w, bv : bv + 6] = 0.0
        qvel[w, ov : ov + 6] = 0.0
        dx, dy, dyaw = s.target
        txy = obj_xy + dx * fwd + dy * left
        tyaw = math.atan2(math.sin(oyaw + math.radians(dyaw)), math.cos(oyaw + math.radians(dyaw)))
        target[w] = (txy[0], txy[1], tyaw)
    dev = sim.device
    with wp.ScopedDevice(dev):
        sim.d.qpos.assign(qpos)
        sim.d.qvel.assign(qvel)
        env.target.assign(target)
        env.reward.reset(wp.ones(n, dtype=int), sim.d.qpos, env.target)
        env.observe()  # o_0^p of the scripted state (the env's reset computed it for its own draw)


# ------------------------------------------------------------------------------------------------
# Recorded rollouts


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """Yaw of (w, x, y, z) quaternions (..., 4)."""
    w, x, y, z = (q[..., i] for i in range(4))
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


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

    disturb: {"fraction", "latest_step", "shift", "turn_deg"} (eval_push.DISTURB) applies the Fig. 5
    disturbance (`PlannerEnv.disturb_midway`) once per world.
    """
    import torch

    from helom.envs.planner import OUTCOME_NAMES
    from helom.figures.common import progress

    n = env.num_envs
    obs = env.reset()
    setup_scenarios(env, scenarios)
    obs = {"policy": env.obs.obs_torch}
    sim = env.core.sim
    steps = min(int(round(seconds / env.dt)), env.max_episode_length)
    hold = int(round(hold_after_success / env.dt))
    geom_size = sim.m.geom_size.numpy()
    size = env.object_size.numpy().astype(np.float64)
    types = env.object_type.numpy()
    recs = [
        PushRecord(
            scenario=s,
            dt=env.dt,
            qpos=np.zeros(0),
            contact=np.zeros(0),
            target=env.target.numpy()[w].astype(np.float64),
            object_type=int(types[w]),
            object_size=size[w],
            base_qposadr=env.core.base_qposadr,
            object_qposadr=env.object_qposadr,
            geom_size=geom_size[w % geom_size.shape[0]].astype(np.float64) if env.primitive else None,
        )
        for w, s in enumerate(scenarios)
    ]
    qpos0 = sim.d.qpos.numpy().astype(np.float64)
    states = [[qpos0[w]] for w in range(n)]
    contacts = [[np.zeros(2)] for _ in range(n)]
    active = np.ones(n, dtype=bool)
    turn = None
    if disturb is not None:
        env.disturbed.zero_()
        turn = tuple(math.radians(x) for x in disturb["turn_deg"])
    for _ in progress(range(steps), steps, desc, progress_bar):
        with torch.inference_mode():
            actions = planner.module(obs["policy"], obs["policy"][:, None])
        obs, _, done, _ = env.step(actions)
        pre = sim.d.qpos.numpy().astype(np.float64) if disturb is not None else None
        if disturb is not None:
            env.disturb_midway(
                seed=disturb_seed,
                fraction=disturb["fraction"],
                latest_step=disturb["latest_step"],
                shift=tuple(disturb["shift"]),
                turn=turn,
            )
        qpos = sim.d.qpos.numpy().astype(np.float64)
        contact = env.priv.contact.numpy()
        reached = env.reached.numpy()
        done_np = done.cpu().numpy()
        outcome = env.last_outcome.numpy()
        flags = env.disturbed.numpy() if disturb is not None else None
        for w in np.nonzero(active)[0]:
            r = recs[w]
            if done_np[w]:  # the state now held is the next episode's reset: keep the last one
                r.end = OUTCOME_NAMES[int(outcome[w])]
                active[w] = False
                continue
            states[w].append(qpos[w])
            contacts[w].append(contact[w].astype(np.float64))
            k = len(states[w]) - 1
            if flags is not None and flags[w] and r.disturb_step < 0:
                r.disturb_step, r.pre_disturb_qpos = k, pre[w]
            if reached[w] and r.success_step < 0:
                r.success_step = k
            if r.success_step >= 0 and k - r.success_step >= hold:
                r.end = "success"
                active[w] = False
        if not active.any():
            break
    for w, r in enumerate(recs):
        r.qpos = np.asarray(states[w])
        r.contact = np.asarray(contacts[w])
        if r.end == "budget" and r.success_step >= 0:
            r.end = "success"
    return recs
