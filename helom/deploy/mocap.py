"""Motion-capture poses -> the pose part of the Planner observation (HeLoM IV-B.2), plain numpy.

On the real robot an optical motion capture system gives the world-frame poses of the robot base
and of the object; the current and target object poses are moved into the base frame and fed to the
Planner. `planner_pose_obs` returns exactly the first 12 entries of o_t^p as `kernels.planner_obs`
computes them in simulation (see that module for the encoding):

    [p_object (3), R_object (3) = object x axis, p_object^cmd (3), R_object^cmd (3) = target x axis]

all in the base frame. The target's height and its roll/pitch are not commanded: the target takes
the object's current height and its yaw only (ZYX yaw of the target quaternion), as in the kernel.

The poses must be those of the frames the simulation uses: the base free-joint frame and the object
body frame (origin at the object's geometric centre). If the motion-capture rigid bodies are
defined elsewhere on the robot or object, convert them first (not done here).
Quaternions default to MuJoCo's (w, x, y, z); many mocap SDKs / ROS give (x, y, z, w):
pass quat_order="xyzw" for those.
"""

from __future__ import annotations

import numpy as np

_ORDERS = ("wxyz", "xyzw")


def _wxyz(q: np.ndarray, quat_order: str, name: str) -> np.ndarray:
    if quat_order not in _ORDERS:
        raise ValueError(f"helom/deploy/mocap.py: quat_order must be one of {_ORDERS}, got {quat_order!r}")
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1] != 4:
        raise ValueError(f"helom/deploy/mocap.py: {name} must have last dimension 4, got shape {q.shape}")
    if quat_order == "xyzw":
        q = q[..., [3, 0, 1, 2]]
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < 1e-9):
        raise ValueError(f"helom/deploy/mocap.py: {name} contains a zero quaternion")
    return q / norm


def _vec3(v: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    if v.shape[-1] != 3:
        raise ValueError(f"helom/deploy/mocap.py: {name} must have last dimension 3, got shape {v.shape}")
    return v


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates v (..., 3) by the unit (w, x, y, z) quaternions q (..., 4) (frame -> world)."""
    s = q[..., :1]
    u = q[..., 1:]
    return (
        2.0 * np.sum(u * v, -1, keepdims=True) * u
        + (s * s - np.sum(u * u, -1, keepdims=True)) * v
        + (2.0 * s * np.cross(u, v))
    )


def quat_rotate_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates v (..., 3) by the inverse of the unit (w, x, y, z) quaternions q (world -> frame)."""
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_rotate(conj, v)


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """ZYX yaw (rad) of unit (w, x, y, z) quaternions q (..., 4)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def planner_pose_obs_xyyaw(
    base_pos: np.ndarray,
    base_quat: np.ndarray,
    obj_pos: np.ndarray,
    obj_quat: np.ndarray,
    target: np.ndarray,
    *,
    quat_order: str = "wxyz",
) -> np.ndarray:
    """First 12 entries of o_t^p from world poses and a target (..., 3) = (x*, y*, yaw*).

    Shapes broadcast over leading dimensions: positions (..., 3), quaternions (..., 4). float64.
    """
    pb = _vec3(base_pos, "base_pos")
    qb = _wxyz(base_quat, quat_order, "base_quat")
    po = _vec3(obj_pos, "obj_pos")
    qo = _wxyz(obj_quat, quat_order, "obj_quat")
    tgt = _vec3(target, "target")
    ex = np.array([1.0, 0.0, 0.0])
    p_obj = quat_rotate_inv(qb, po - pb)
    r_obj = quat_rotate_inv(qb, quat_rotate(qo, np.broadcast_to(ex, po.shape)))
    tgt_world = np.stack(np.broadcast_arrays(tgt[..., 0], tgt[..., 1], po[..., 2]), -1)
    p_cmd = quat_rotate_inv(qb, tgt_world - pb)
    yaw = tgt[..., 2]
    r_cmd = quat_rotate_inv(qb, np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], -1))
    return np.concatenate(np.broadcast_arrays(p_obj, r_obj, p_cmd, r_cmd), axis=-1)


def planner_pose_obs(
    base_pos: np.ndarray,
    base_quat: np.ndarray,
    obj_pos: np.ndarray,
    obj_quat: np.ndarray,
    target_pos: np.ndarray,
    target_quat: np.ndarray,
    *,
    quat_order: str = "wxyz",
) -> np.ndarray:
    """First 12 entries of o_t^p from motion-capture world poses of the base, object and target.

    The target pose is reduced to (x*, y*, yaw*): target_pos[..., 2] and the target's roll/pitch are
    ignored (module doc). Returns (..., 12) float64.
    """
    tp = _vec3(target_pos, "target_pos")
    yaw = quat_yaw(_wxyz(target_quat, quat_order, "target_quat"))
    target = np.stack(np.broadcast_arrays(tp[..., 0], tp[..., 1], yaw), -1)
    return planner_pose_obs_xyyaw(base_pos, base_quat, obj_pos, obj_quat, target, quat_order=quat_order)


def planner_obs(pose_obs: np.ndarray, controller_obs: np.ndarray) -> np.ndarray:
    """o_t^p = [pose part (12), o_t^c] as float32, for feeding the exported Planner actor."""
    return np.concatenate([np.asarray(pose_obs), np.asarray(controller_obs)], axis=-1).astype(np.float32)
