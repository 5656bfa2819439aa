"""kernels/math.py against MuJoCo's own quaternion routines (w, x, y, z) and numpy."""

import mujoco
import numpy as np
import warp as wp

from kernels.math import (
    free_quat,
    projected_gravity,
    quat_rotate,
    quat_rotate_inv,
    quat_yaw,
    wrap_to_pi,
)


@wp.kernel
def _eval_math(
    quat_in: wp.array[wp.quat],
    vec_in: wp.array[wp.vec3],
    angle_in: wp.array[float],
    qpos_in: wp.array2d[float],
    rot_out: wp.array[wp.vec3],
    rot_inv_out: wp.array[wp.vec3],
    yaw_out: wp.array[float],
    grav_out: wp.array[wp.vec3],
    wrap_out: wp.array[float],
    free_quat_out: wp.array[wp.quat],
):
    i = wp.tid()
    q = quat_in[i]
    v = vec_in[i]
    rot_out[i] = quat_rotate(q, v)
    rot_inv_out[i] = quat_rotate_inv(q, v)
    yaw_out[i] = quat_yaw(q)
    grav_out[i] = projected_gravity(q)
    wrap_out[i] = wrap_to_pi(angle_in[i])
    free_quat_out[i] = free_quat(qpos_in, i, 2)


def test_math_funcs_match_mujoco():
    rng = np.random.default_rng(0)
    n = 8
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    vec = rng.normal(size=(n, 3))
    angle = rng.uniform(-12.0, 12.0, size=n)
    angle[0], angle[1] = np.pi, -np.pi
    qpos = rng.normal(size=(n, 10))
    qpos[:, 5:9] = quat * 1.7  # free-joint quaternion at adr 2 + 3, deliberately not unit

    f = lambda a, t: wp.array(a.astype(np.float32), dtype=t)  # noqa: E731
    outs = [wp.zeros(n, dtype=t) for t in (wp.vec3, wp.vec3, float, wp.vec3, float, wp.quat)]
    wp.launch(
        _eval_math,
        dim=n,
        inputs=[f(quat, wp.quat), f(vec, wp.vec3), f(angle, float), f(qpos, float)],
        outputs=outs,
    )
    rot, rot_inv, yaw, grav, wrap, fq = (o.numpy() for o in outs)

    for i in range(n):
        ref = np.zeros(3)
        mujoco.mju_rotVecQuat(ref, vec[i], quat[i])
        np.testing.assert_allclose(rot[i], ref, atol=1e-5)
        neg = np.zeros(4)
        mujoco.mju_negQuat(neg, quat[i])
        mujoco.mju_rotVecQuat(ref, vec[i], neg)
        np.testing.assert_allclose(rot_inv[i], ref, atol=1e-5)
        mujoco.mju_rotVecQuat(ref, np.array([0.0, 0.0, -1.0]), neg)
        np.testing.assert_allclose(grav[i], ref, atol=1e-5)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, quat[i])
        mat = mat.reshape(3, 3)
        np.testing.assert_allclose(yaw[i], np.arctan2(mat[1, 0], mat[0, 0]), atol=1e-5)
    np.testing.assert_allclose(fq, quat, atol=1e-6)
    wrapped = (angle + np.pi) % (2 * np.pi) - np.pi
    assert np.all(wrap >= -np.pi - 1e-6) and np.all(wrap < np.pi + 1e-6)
    np.testing.assert_allclose(np.cos(wrap), np.cos(angle), atol=1e-5)
    np.testing.assert_allclose(wrap[2:], wrapped[2:], atol=1e-5)


def test_yaw_of_pure_yaw_quat_and_upright_gravity():
    yaws = np.linspace(-3.0, 3.0, 7)
    quat = np.stack([np.cos(yaws / 2), 0 * yaws, 0 * yaws, np.sin(yaws / 2)], axis=1).astype(np.float32)
    n = len(yaws)
    outs = [wp.zeros(n, dtype=t) for t in (wp.vec3, wp.vec3, float, wp.vec3, float, wp.quat)]
    qpos = np.zeros((n, 10), np.float32)
    qpos[:, 5] = 1.0
    wp.launch(
        _eval_math,
        dim=n,
        inputs=[
            wp.array(quat, dtype=wp.quat),
            wp.zeros(n, dtype=wp.vec3),
            wp.zeros(n, dtype=float),
            wp.array(qpos, dtype=float),
        ],
        outputs=outs,
    )
    np.testing.assert_allclose(outs[2].numpy(), yaws, atol=1e-5)
    np.testing.assert_allclose(outs[3].numpy(), np.tile([0.0, 0.0, -1.0], (n, 1)), atol=1e-6)
