"""Scripted push scenarios on the batched PlannerEnv (figure traces, scripts/play.py, push_feasibility.py).

A `Scenario` fixes what the training distribution draws at random: the object (box, cylinder or a
cached irregular coacd object; size, mass, COM, frictions), the robot's heading, and the target as a
displacement (dx, dy, dyaw) in the robot's initial frame. `setup_scenarios` runs after
`PlannerEnv.reset()` and overwrites, per world, the object's model fields exactly as the env's own
reset would (`object_batch_arrays` -> `apply_object_batch`, the packed x_t^p row), the robot and
object poses (object in front of the robot, `gap` beyond its front-most point, as `place_episode`)
and the target, then refreshes the planner reward's start distance and the observations. The robot
keeps its nominal parameters (`make_env` switches the Table IV randomization off).

`make_env` builds the env in the training "hold" mode (the episode goes on after the first success),
so a trace's last recorded state is the real final state and not the next episode's reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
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
        stagger_episodes=False,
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
# Angles


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """Yaw of (w, x, y, z) quaternions (..., 4)."""
    w, x, y, z = (q[..., i] for i in range(4))
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
