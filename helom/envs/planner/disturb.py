"""The Planner env's Fig. 5 disturbance (an evaluation hook, and a named variant's training event) and the
object's world yaw.

Evaluations launch them after `step()` (`PlannerEnv.disturb_midway` / `object_yaw`). A training env
with `PlannerEnvConfig.disturb_prob` > 0 (a named variant, not the paper's method) arms the
disturbance for that share of its episodes at their reset (`arm_for_training`) and applies it inside
its step, right after the physics (so the step's termination, rewards and observations see the moved
object, and the CUDA graph holds it).

The disturbance moves the object in one step (a person lifting it aside, as in Fig. 5). Moved blindly
it could land on the legs or the chassis that were pushing it: the contact solver then throws it out
of the overlap (femur, tibia and chassis overlaps of 1-11 cm were seen right after it), and 10 of the
15 tilts of 32 disturbed CPU episodes (2026-12-24, before the clearance below) came within 0.6 s of
the disturbance. So the object lands clear of the robot's collision geoms (`RobotProbes`: points
along each geom with their radius): the drawn side if it is clear, else the other side, else moved
further away from the robot in 5 cm steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import torch
import warp as wp

from kernels.geometry import point_box_distance, point_cylinder_distance, yaw_quat
from kernels.math import free_quat, quat_yaw

if TYPE_CHECKING:
    from helom.envs.planner.env import PlannerEnv

wp.set_module_options({"enable_backward": False})

_UNBOUNDED = wp.constant(1.0e6)  # half height of the footprint's solid: no distance along z


@wp.func
def _quat_mul(a: wp.quat, b: wp.quat) -> wp.quat:
    """Hamilton product of (w, x, y, z) quaternions."""
    return wp.quat(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )


@wp.func
def _footprint_distance(point: wp.vec2, center: wp.vec2, yaw: float, is_cyl: int, size: wp.vec3) -> float:
    """Ground-plane distance from `point` to the footprint of an upright object (box of full extents
    size.x x size.y turned by `yaw`, or cylinder of diameter size.x) at `center`; 0 inside
    (kernels.geometry's convention, with the solid made unbounded in z)."""
    p = wp.vec3(point[0], point[1], 0.0)
    pos = wp.vec3(center[0], center[1], 0.0)
    c, s = wp.cos(yaw), wp.sin(yaw)
    rot = wp.mat33(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)  # about z, local -> world (row-major)
    if is_cyl != 0:
        return point_cylinder_distance(p, pos, rot, 0.5 * size[0], _UNBOUNDED)
    return point_box_distance(p, pos, rot, wp.vec3(0.5 * size[0], 0.5 * size[1], _UNBOUNDED))


@wp.func
def _clear_of_robot(
    geom_xpos_in: wp.array2d[wp.vec3],
    geom_xmat_in: wp.array2d[wp.mat33],
    probe_geom: wp.array[int],
    probe_offset: wp.array[wp.vec3],
    probe_radius: wp.array[float],
    worldid: int,
    center: wp.vec2,
    yaw: float,
    is_cyl: int,
    size: wp.vec3,
    clearance: float,
) -> int:
    """1 if every robot probe is at least its radius + `clearance` from the object's footprint (a probe
    inside it, distance 0, is never clear while radius + clearance > 0, as RobotProbes' radii are)."""
    for k in range(probe_geom.shape[0]):
        g = probe_geom[k]
        p = geom_xpos_in[worldid, g] + geom_xmat_in[worldid, g] * probe_offset[k]
        if _footprint_distance(wp.vec2(p[0], p[1]), center, yaw, is_cyl, size) < probe_radius[k] + clearance:
            return 0
    return 1


def robot_collision_geoms(mjm: mujoco.MjModel, object_geoms) -> list[int]:
    """The geoms that can touch the object: on a body (not the world), colliding, not the object's."""
    skip = {int(g) for g in object_geoms}
    return [
        g
        for g in range(mjm.ngeom)
        if g not in skip and mjm.geom_bodyid[g] != 0 and (mjm.geom_contype[g] or mjm.geom_conaffinity[g])
    ]


@dataclass
class RobotProbes:
    """Points covering the robot's collision geoms, for the disturbance's landing check: probe k is
    `offset[k]` in geom `geom[k]`'s frame with radius `radius[k]` (spheres: the center; capsules and
    cylinders: points along the axis; boxes: a grid over the face through the center, radius the half
    height; other types: the center with the bounding radius). Spacing <= `spacing` m."""

    geom: wp.array
    offset: wp.array
    radius: wp.array

    @classmethod
    def of(cls, mjm: mujoco.MjModel, geoms: list[int], device, spacing: float = 0.05) -> RobotProbes:
        """Probes of `geoms` (`robot_collision_geoms`)."""
        g_all, off, rad = [], [], []
        for g in geoms:
            t, sz = int(mjm.geom_type[g]), mjm.geom_size[g]  # int: numpy ints miss `in` on mjtGeom
            if t == mujoco.mjtGeom.mjGEOM_SPHERE:
                pts, r = [(0.0, 0.0, 0.0)], sz[0]
            elif t in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
                n = int(np.ceil(2 * sz[1] / spacing)) + 1
                pts, r = [(0.0, 0.0, z) for z in np.linspace(-sz[1], sz[1], n)], sz[0]
            elif t == mujoco.mjtGeom.mjGEOM_BOX:
                nx, ny = (int(np.ceil(2 * h / spacing)) + 1 for h in sz[:2])
                xs, ys = np.linspace(-sz[0], sz[0], nx), np.linspace(-sz[1], sz[1], ny)
                pts, r = [(x, y, 0.0) for x in xs for y in ys], sz[2]
            else:
                pts, r = [(0.0, 0.0, 0.0)], mjm.geom_rbound[g]
            g_all += [g] * len(pts)
            off += pts
            rad += [float(r)] * len(pts)
        return cls(
            geom=wp.array(np.array(g_all, np.int32), dtype=int, device=device),
            offset=wp.array(np.array(off, np.float32).reshape(-1, 3), dtype=wp.vec3, device=device),
            radius=wp.array(np.array(rad, np.float32), dtype=float, device=device),
        )


@wp.kernel
def disturb_object_midway(
    # In:
    seed: int,
    base_qposadr: int,
    object_qposadr: int,
    object_dofadr: int,
    probe_geom: wp.array[int],
    probe_offset: wp.array[wp.vec3],
    probe_radius: wp.array[float],
    fraction: float,
    latest_step: int,
    shift: wp.vec2,
    turn: wp.vec2,
    clearance: float,
    away_step: float,
    away_steps: int,
    target_in: wp.array2d[float],
    d_task_in: wp.array[float],
    episode_step_in: wp.array[int],
    object_type_in: wp.array[int],
    object_size_in: wp.array[wp.vec3],
    draw_in: wp.array[int],
    # Data in:
    geom_xpos_in: wp.array2d[wp.vec3],
    geom_xmat_in: wp.array2d[wp.mat33],
    # Data out:
    qpos_out: wp.array2d[float],
    qvel_out: wp.array2d[float],
    # Out:
    disturbed_out: wp.array[int],
):
    """Paper Fig. 5 disturbance, once per world (disturbed == 0): launch (nworld,).

    Fires when the object has covered (1 - fraction) of its start distance to the target, or at
    `latest_step`: the object jumps sideways (perpendicular to object -> target, random side) by
    U(shift) m and turns by +-U(turn) rad about world z, and stops. It lands at least `clearance` m
    from the robot (`RobotProbes`): the drawn side, else the other, else each side again moved
    `away_step` m further from the robot base, up to `away_steps` times (module doc); if nothing is
    clear, the last candidate. Its random draws are keyed by (seed, world, draw_in[world]): the
    evaluations' counters stay 0, a training env's count its episodes (`arm_disturbance`).
    """
    worldid = wp.tid()
    if disturbed_out[worldid] != 0 or episode_step_in[worldid] < 1:
        return
    a = object_qposadr
    delta = wp.vec2(
        target_in[worldid, 0] - qpos_out[worldid, a], target_in[worldid, 1] - qpos_out[worldid, a + 1]
    )
    d = wp.length(delta)
    if d > fraction * d_task_in[worldid] and episode_step_in[worldid] < latest_step:
        return
    rng = wp.rand_init(seed, worldid + draw_in[worldid] * disturbed_out.shape[0])
    side = float(1.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if wp.randf(rng) < 0.5:
        side = -1.0
    sign = float(1.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if wp.randf(rng) < 0.5:
        sign = -1.0
    mag = wp.randf(rng, shift[0], shift[1])
    dyaw = sign * wp.randf(rng, turn[0], turn[1])
    n = wp.vec2(1.0, 0.0)
    if d > 1.0e-6:
        n = delta / d
    perp = wp.vec2(-n[1], n[0])
    p = wp.vec2(qpos_out[worldid, a], qpos_out[worldid, a + 1])
    away = p - wp.vec2(qpos_out[worldid, base_qposadr], qpos_out[worldid, base_qposadr + 1])
    if wp.length(away) > 1.0e-6:
        away = wp.normalize(away)
    yaw = quat_yaw(free_quat(qpos_out, worldid, a)) + dyaw
    is_cyl = object_type_in[worldid]
    size = object_size_in[worldid]
    best = p + side * mag * perp
    found = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(away_steps + 1):
        for j in range(2):
            if found == 0:
                s = side
                if j == 1:
                    s = -side
                best = p + s * mag * perp + float(i) * away_step * away
                found = _clear_of_robot(
                    geom_xpos_in,
                    geom_xmat_in,
                    probe_geom,
                    probe_offset,
                    probe_radius,
                    worldid,
                    best,
                    yaw,
                    is_cyl,
                    size,
                    clearance,
                )
    qpos_out[worldid, a] = best[0]
    qpos_out[worldid, a + 1] = best[1]
    q = _quat_mul(yaw_quat(dyaw), free_quat(qpos_out, worldid, a))
    for i in range(4):
        qpos_out[worldid, a + 3 + i] = q[i]
    for i in range(6):
        qvel_out[worldid, object_dofadr + i] = 0.0
    disturbed_out[worldid] = 1


ARM_SEED_OFFSET = 7919
"""The arming stream's seed is the env's + this, so that whether an episode is disturbed and how are
independent draws (the disturbance itself is seeded with the env's seed)."""


@wp.kernel
def arm_disturbance(
    # In:
    seed: int,
    prob: float,
    mask_in: wp.array[int],
    # Out:
    draw_out: wp.array[int],
    disturbed_out: wp.array[int],
):
    """Training disturbances (PlannerEnvConfig.disturb_prob): each reset world's new episode meets the
    Fig. 5 disturbance with probability `prob` (disturbed 0: armed) or not (1), and takes the next
    draw of its side, size and turn (draw_out counts the world's episodes); launch (nworld,)."""
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    draw_out[worldid] = draw_out[worldid] + 1
    rng = wp.rand_init(seed, worldid + draw_out[worldid] * mask_in.shape[0])
    if wp.randf(rng) < prob:
        disturbed_out[worldid] = 0
    else:
        disturbed_out[worldid] = 1


def arm_for_training(env: PlannerEnv, mask: wp.array) -> None:
    """`arm_disturbance` on `env`'s worlds in `mask` (its reset), seeded from the env's seed."""
    wp.launch(
        arm_disturbance,
        dim=env.num_envs,
        inputs=[ARM_SEED_OFFSET + int(env.cfg.seed), float(env.cfg.disturb_prob), mask],
        outputs=[env.disturb_draw, env.disturbed],
        device=env.core.sim.device,
    )


@wp.kernel
def object_yaw_kernel(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    # Out:
    yaw_out: wp.array[float],
):
    """World yaw of the object (for tests and evaluation); launch (nworld,)."""
    worldid = wp.tid()
    yaw_out[worldid] = quat_yaw(free_quat(qpos_in, worldid, object_qposadr))


def disturb_midway(
    env: PlannerEnv,
    seed: int = 0,
    fraction: float = 0.6,
    latest_step: int = 400,
    shift: tuple[float, float] = (0.2, 0.4),
    turn: tuple[float, float] = (math.radians(20.0), math.radians(45.0)),
    clearance: float = 0.05,
    away_step: float = 0.05,
    away_steps: int = 8,
) -> None:
    """Launch `disturb_object_midway` on `env`'s worlds not yet `disturbed`: once the object has covered
    (1 - fraction) of its start distance to the target (or at `latest_step`), it jumps sideways by
    U(shift) m and turns by +-U(turn) rad, landing `clearance` m clear of the robot's collision geoms
    (`env.robot_probes`; module doc)."""
    d = env.core.sim.d
    wp.launch(
        disturb_object_midway,
        dim=env.num_envs,
        inputs=[
            int(seed),
            env.core.base_qposadr,
            env.object_qposadr,
            env.object_dofadr,
            env.robot_probes.geom,
            env.robot_probes.offset,
            env.robot_probes.radius,
            float(fraction),
            int(latest_step),
            wp.vec2(*shift),
            wp.vec2(*turn),
            float(clearance),
            float(away_step),
            int(away_steps),
            env.target,
            env.reward.d_task,
            env.episode_step,
            env.object_type,
            env.object_size,
            env.disturb_draw,
            d.geom_xpos,
            d.geom_xmat,
        ],
        outputs=[d.qpos, d.qvel, env.disturbed],
        device=env.core.sim.device,
    )


def object_yaw(env: PlannerEnv) -> torch.Tensor:
    """(N,) world yaw of `env`'s objects (a fresh tensor)."""
    wp.launch(
        object_yaw_kernel,
        dim=env.num_envs,
        inputs=[env.core.sim.d.qpos, env.object_qposadr],
        outputs=[env.object_yaw_out],
        device=env.core.sim.device,
    )
    return wp.to_torch(env.object_yaw_out).clone()
