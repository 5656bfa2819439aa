"""helom/deploy/mocap.py matches the Warp planner observation (kernels/planner_obs.py)."""

import numpy as np
import pytest
import warp as wp

from helom.deploy.mocap import planner_obs, planner_pose_obs, planner_pose_obs_xyyaw
from kernels.planner_obs import PlannerObs

NWORLD = 8


def _random_quat(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q * np.sign(q[:, :1])  # also covers both quaternion signs below


def _kernel_pose_obs(base_pos, base_quat, obj_pos, obj_quat, target_xyyaw):
    qpos = np.concatenate([base_pos, base_quat, obj_pos, obj_quat], 1).astype(np.float32)
    obs = PlannerObs(NWORLD, base_qposadr=0, object_qposadr=7, ncontroller_obs=69)
    oc = np.arange(NWORLD * 69, dtype=np.float32).reshape(NWORLD, 69)
    obs.compute(wp.array(qpos), wp.array(target_xyyaw.astype(np.float32)), wp.array(oc))
    return obs.obs.numpy(), oc


def test_mocap_transform_matches_kernel():
    rng = np.random.default_rng(0)
    base_pos = rng.uniform(-3, 3, (NWORLD, 3))
    base_pos[:, 2] = rng.uniform(0.1, 0.4, NWORLD)
    base_quat = _random_quat(rng, NWORLD)
    obj_pos = rng.uniform(-3, 3, (NWORLD, 3))
    obj_quat = _random_quat(rng, NWORLD)
    obj_quat[::2] *= -1  # q and -q are the same rotation
    target_pos = rng.uniform(-3, 3, (NWORLD, 3))  # z is ignored
    target_quat = _random_quat(rng, NWORLD)  # roll / pitch ignored, only the yaw counts
    w, x, y, z = target_quat.T
    target_yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    # the kernel sees float32 poses: feed the numpy side the same rounded values
    r32 = lambda a: a.astype(np.float32).astype(np.float64)  # noqa: E731
    base_pos, base_quat, obj_pos, obj_quat = map(r32, (base_pos, base_quat, obj_pos, obj_quat))
    target_xyyaw = r32(np.column_stack([target_pos[:, :2], target_yaw]))
    kernel, oc = _kernel_pose_obs(base_pos, base_quat, obj_pos, obj_quat, target_xyyaw)

    got = planner_pose_obs(base_pos, base_quat, obj_pos, obj_quat, target_pos, target_quat)
    assert got.shape == (NWORLD, 12)
    np.testing.assert_allclose(got, kernel[:, :12], atol=1e-5)
    got_xy = planner_pose_obs_xyyaw(base_pos, base_quat, obj_pos, obj_quat, target_xyyaw)
    np.testing.assert_allclose(got_xy, kernel[:, :12], atol=1e-5)
    # full o_t^p
    full = planner_obs(got, oc)
    assert full.shape == (NWORLD, 81) and full.dtype == np.float32
    np.testing.assert_allclose(full, kernel, atol=1e-5)

    # (x, y, z, w) quaternions from a mocap SDK give the same observation
    xyzw = lambda q: q[..., [1, 2, 3, 0]]  # noqa: E731
    got_xyzw = planner_pose_obs(
        base_pos, xyzw(base_quat), obj_pos, xyzw(obj_quat), target_pos, xyzw(target_quat), quat_order="xyzw"
    )
    np.testing.assert_allclose(got_xyzw, got, atol=1e-12)

    # single poses (no batch dimension) and an unnormalized quaternion work the same
    one = planner_pose_obs(
        base_pos[3], 2.0 * base_quat[3], obj_pos[3], obj_quat[3], target_pos[3], target_quat[3]
    )
    np.testing.assert_allclose(one, got[3], atol=1e-12)


def test_mocap_rejects_bad_input():
    z3, q = np.zeros(3), np.array([1.0, 0, 0, 0])
    with pytest.raises(ValueError, match="quat_order"):
        planner_pose_obs(z3, q, z3, q, z3, q, quat_order="zyxw")
    with pytest.raises(ValueError, match="obj_quat"):
        planner_pose_obs(z3, q, z3, np.zeros(4), z3, q)
    with pytest.raises(ValueError, match="base_pos"):
        planner_pose_obs(np.zeros(2), q, z3, q, z3, q)
