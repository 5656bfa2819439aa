"""Where a new Planner episode starts: object pose, target and the robot's base pose (package doc).

`place_episode` runs inside the captured step after the robot's own reset (home joints, zero
velocities) and the object and curriculum draws; `front_reach` is computed once on the host from
the model.
"""

from __future__ import annotations

import mujoco
import numpy as np
import warp as wp

from kernels.geometry import yaw_quat
from kernels.math import wrap_to_pi

wp.set_module_options({"enable_backward": False})


@wp.func
def _support_extent(is_cyl: int, half: wp.vec3, object_yaw: float, u: wp.vec2) -> float:
    """Half extent of the upright object along the horizontal unit vector u (support function)."""
    if is_cyl != 0:
        return half[1]
    ex = wp.vec2(wp.cos(object_yaw), wp.sin(object_yaw))
    ey = wp.vec2(-ex[1], ex[0])
    return wp.abs(wp.dot(u, ex)) * half[0] + wp.abs(wp.dot(u, ey)) * half[1]


@wp.kernel
def place_episode(
    # In:
    seed: int,
    base_qposadr: int,
    object_qposadr: int,
    nlevel: int,
    workspace: float,
    target_x_max: float,
    front_reach: float,
    gap: wp.vec2,
    lateral: wp.vec2,
    drop_height: float,
    cmd_default: wp.array[float],
    mask_in: wp.array[int],
    curriculum_target_in: wp.array2d[float],
    curriculum_level_in: wp.array2d[int],
    object_type_in: wp.array[int],
    object_size_in: wp.array[wp.vec3],
    # Data out:
    qpos_out: wp.array2d[float],
    # Out:
    rng_counter_out: wp.array[int],
    target_out: wp.array2d[float],
    command_out: wp.array2d[float],
    command_raw_out: wp.array2d[float],
    last_command_raw_out: wp.array2d[float],
    episode_step_out: wp.array[int],
    episode_start_out: wp.array[int],
    reached_out: wp.array[int],
    success_time_out: wp.array[float],
    fresh_out: wp.array[int],
):
    """Object pose, target and robot base pose of a new episode (layout: module doc); launch (nworld,).

    Runs after the robot's own reset (home joints, zero velocities) and the object and curriculum
    draws; `workspace` is the half side available to object centres and targets.
    """
    worldid = wp.tid()
    if mask_in[worldid] == 0:
        return
    rng = wp.rand_init(seed, worldid + rng_counter_out[worldid] * mask_in.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1

    f = float(curriculum_level_in[worldid, 0] + 1) / float(nlevel)
    dx = wp.randf(rng, -f * target_x_max, f * target_x_max)
    dy = curriculum_target_in[worldid, 0]
    dyaw = curriculum_target_in[worldid, 1]
    a = workspace
    ox = wp.randf(rng, wp.max(-a, -a - dx), wp.min(a, a - dx))
    oy = wp.randf(rng, wp.max(-a, -a - dy), wp.min(a, a - dy))
    oyaw = wp.randf(rng, -wp.pi, wp.pi)
    size = object_size_in[worldid]

    qo = yaw_quat(oyaw)
    qpos_out[worldid, object_qposadr + 0] = ox
    qpos_out[worldid, object_qposadr + 1] = oy
    qpos_out[worldid, object_qposadr + 2] = 0.5 * size[2] + drop_height
    for i in range(4):
        qpos_out[worldid, object_qposadr + 3 + i] = qo[i]
    target_out[worldid, 0] = ox + dx
    target_out[worldid, 1] = oy + dy
    target_out[worldid, 2] = wrap_to_pi(oyaw + dyaw)

    ryaw = wp.randf(rng, -wp.pi, wp.pi)
    fwd = wp.vec2(wp.cos(ryaw), wp.sin(ryaw))
    left = wp.vec2(-fwd[1], fwd[0])
    dist = front_reach + _support_extent(object_type_in[worldid], 0.5 * size, oyaw, fwd)
    dist = dist + wp.randf(rng, gap[0], gap[1])
    lat = wp.randf(rng, lateral[0], lateral[1])
    qb = yaw_quat(ryaw)
    qpos_out[worldid, base_qposadr + 0] = ox - dist * fwd[0] - lat * left[0]
    qpos_out[worldid, base_qposadr + 1] = oy - dist * fwd[1] - lat * left[1]
    for i in range(4):
        qpos_out[worldid, base_qposadr + 3 + i] = qb[i]

    for k in range(cmd_default.shape[0]):
        command_out[worldid, k] = cmd_default[k]
        command_raw_out[worldid, k] = cmd_default[k]
        last_command_raw_out[worldid, k] = cmd_default[k]
    episode_step_out[worldid] = 0
    episode_start_out[worldid] = 0
    reached_out[worldid] = 0
    success_time_out[worldid] = -1.0
    fresh_out[worldid] = 1


def front_reach(
    mjm: mujoco.MjModel, home_key: int, joint_qposadr: np.ndarray, actuator_id: np.ndarray
) -> float:
    """Base-frame x of the robot's front-most collision surface at home (joints at their targets)."""
    d = mujoco.MjData(mjm)
    mujoco.mj_resetDataKeyframe(mjm, d, home_key)
    d.qpos[joint_qposadr] = mjm.key_ctrl[home_key][actuator_id]
    mujoco.mj_kinematics(mjm, d)
    base = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, "base")
    rb, pb = d.xmat[base].reshape(3, 3), d.xpos[base]
    best = 0.0
    for g in range(mjm.ngeom):
        if mjm.body_rootid[mjm.geom_bodyid[g]] != base or mjm.geom_contype[g] == 0:
            continue
        r, p, s = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], mjm.geom_size[g]
        t = mjm.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            pts, rad = [p + r[:, 2] * s[1], p - r[:, 2] * s[1]], s[0]
        elif t == mujoco.mjtGeom.mjGEOM_SPHERE:
            pts, rad = [p], s[0]
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            pts, rad = (
                [p + r @ (np.array([a, b, c]) * s) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)],
                0.0,
            )
        else:
            pts, rad = [p], float(mjm.geom_rbound[g])
        for q in pts:
            best = max(best, float((q - pb) @ rb[:, 0]) + float(rad))
    return best
