"""Evaluation hooks of the Planner env: the paper's Fig. 5 disturbance and the object's world yaw.

Neither is part of a training step; `PlannerEnv.disturb_midway` / `object_yaw` launch them after
`step()`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import torch
import warp as wp

from kernels.geometry import yaw_quat
from kernels.math import free_quat, quat_yaw

if TYPE_CHECKING:
    from helom.envs.planner.env import PlannerEnv

wp.set_module_options({"enable_backward": False})


@wp.func
def _quat_mul(a: wp.quat, b: wp.quat) -> wp.quat:
    """Hamilton product of (w, x, y, z) quaternions."""
    return wp.quat(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )


@wp.kernel
def disturb_object_midway(
    # In:
    seed: int,
    object_qposadr: int,
    object_dofadr: int,
    fraction: float,
    latest_step: int,
    shift: wp.vec2,
    turn: wp.vec2,
    target_in: wp.array2d[float],
    d_task_in: wp.array[float],
    episode_step_in: wp.array[int],
    # Data out:
    qpos_out: wp.array2d[float],
    qvel_out: wp.array2d[float],
    # Out:
    disturbed_out: wp.array[int],
):
    """Paper Fig. 5 disturbance, once per world (disturbed == 0): launch (nworld,).

    Fires when the object has covered (1 - fraction) of its start distance to the target, or at
    `latest_step`: the object jumps sideways (perpendicular to object -> target, random side) by
    U(shift) m and turns by +-U(turn) rad about world z, and stops.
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
    rng = wp.rand_init(seed, worldid)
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
    qpos_out[worldid, a] = qpos_out[worldid, a] + side * mag * perp[0]
    qpos_out[worldid, a + 1] = qpos_out[worldid, a + 1] + side * mag * perp[1]
    q = _quat_mul(yaw_quat(dyaw), free_quat(qpos_out, worldid, a))
    for i in range(4):
        qpos_out[worldid, a + 3 + i] = q[i]
    for i in range(6):
        qvel_out[worldid, object_dofadr + i] = 0.0
    disturbed_out[worldid] = 1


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
) -> None:
    """Launch `disturb_object_midway` on `env`'s worlds not yet `disturbed`: once the object has covered
    (1 - fraction) of its start distance to the target (or at `latest_step`), it jumps sideways by
    U(shift) m and turns by +-U(turn) rad."""
    d = env.core.sim.d
    wp.launch(
        disturb_object_midway,
        dim=env.num_envs,
        inputs=[
            int(seed),
            env.object_qposadr,
            env.object_dofadr,
            float(fraction),
            int(latest_step),
            wp.vec2(*shift),
            wp.vec2(*turn),
            env.target,
            env.reward.d_task,
            env.episode_step,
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
