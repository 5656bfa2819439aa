"""kernels/observations.py against numpy references on random states with non-trivial index layouts."""

import numpy as np
import pytest
import warp as wp

from kernels.observations import (
    ControllerObs,
    FootPosBase,
    PrivilegedObs,
    controller_obs_size,
    privileged_obs_size,
)

NWORLD = 5
NJ = 4
NCMD = 9
BASE_QADR, BASE_DADR = 1, 2  # free joint not first: indices must come from the inputs
JOINT_QADR = np.array([12, 8, 9, 11])
JOINT_DADR = np.array([10, 8, 9, 11])
NQ, NV = 14, 13


def quat_rot_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates v by the inverse of unit (w, x, y, z) quaternions q via rotation matrices; batched."""
    w, x, y, z = q.T
    r = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    return np.einsum("nji,nj->ni", r, v)


def random_state(rng):
    qpos = rng.normal(size=(NWORLD, NQ))
    quat = rng.normal(size=(NWORLD, 4))
    qpos[:, BASE_QADR + 3 : BASE_QADR + 7] = quat  # not normalized: the kernel normalizes
    qvel = rng.normal(size=(NWORLD, NV))
    return qpos, qvel, quat / np.linalg.norm(quat, axis=1, keepdims=True)


def f32(a):
    return wp.array(np.asarray(a, np.float32), dtype=float)


def test_sizes():
    assert controller_obs_size(18, 9) == 69  # Daisy, paper eq. (1)
    assert privileged_obs_size(6, 8) == 18


@pytest.mark.parametrize("clip", [0.0, 1.5])
def test_controller_obs(clip):
    rng = np.random.default_rng(1)
    qpos, qvel, quat = random_state(rng)
    last_action = rng.normal(size=(NWORLD, NJ))
    command = rng.normal(size=(NWORLD, NCMD))
    default = rng.normal(size=(NWORLD, NJ))  # per-world defaults
    nobs = controller_obs_size(NJ, NCMD)
    scale = rng.uniform(0.5, 2.0, size=nobs)

    obs = ControllerObs(
        NWORLD,
        base_qposadr=BASE_QADR,
        base_dofadr=BASE_DADR,
        joint_qposadr=JOINT_QADR,
        joint_dofadr=JOINT_DADR,
        default_joint_pos=default,
        ncmd=NCMD,
        obs_scale=scale,
        obs_clip=clip,
    )
    obs.compute(f32(qpos), f32(qvel), f32(last_action), f32(command))

    grav = quat_rot_inv(quat, np.tile([0.0, 0.0, -1.0], (NWORLD, 1)))
    ref = (
        np.concatenate(
            [
                qvel[:, BASE_DADR + 3 : BASE_DADR + 6],
                grav,
                qpos[:, JOINT_QADR] - default,
                qvel[:, JOINT_DADR],
                last_action,
                command,
            ],
            axis=1,
        )
        * scale
    )
    if clip > 0:
        ref = np.clip(ref, -clip, clip)
    assert obs.obs_torch.shape == (NWORLD, nobs)
    np.testing.assert_allclose(obs.obs_torch.numpy(), ref, atol=1e-5)
    assert obs.obs_torch.data_ptr() == obs.obs.ptr  # zero-copy view


def test_privileged_obs_and_shared_params():
    rng = np.random.default_rng(2)
    qpos, qvel, quat = random_state(rng)
    nsensor = 7
    touch_adr = np.array([5, 0, 3])
    sensordata = rng.uniform(0.0, 2.0, size=(NWORLD, nsensor))
    params_all = rng.normal(size=(NWORLD, 8))
    npriv = privileged_obs_size(3, 8)
    scale = rng.uniform(0.5, 2.0, size=npriv)
    priv = PrivilegedObs(
        NWORLD,
        base_qposadr=BASE_QADR,
        base_dofadr=BASE_DADR,
        foot_touch_adr=touch_adr,
        nparam=8,
        contact_threshold=1.0,
        priv_scale=scale,
    )

    v_base = quat_rot_inv(quat, qvel[:, BASE_DADR : BASE_DADR + 3])
    contact = (sensordata[:, touch_adr] > 1.0).astype(float)
    for params in (params_all, params_all[:1]):  # per-world rows, then one row shared by all worlds
        priv.compute(f32(qpos), f32(qvel), f32(sensordata), f32(params))
        p = np.broadcast_to(params, (NWORLD, 8))
        ref = np.concatenate([v_base, qpos[:, BASE_QADR + 2 : BASE_QADR + 3], contact, p], axis=1) * scale
        np.testing.assert_allclose(priv.priv_torch.numpy(), ref, atol=1e-5)

    with pytest.raises(ValueError, match="params"):
        priv.compute(f32(qpos), f32(qvel), f32(sensordata), f32(params_all[:, :5]))


def test_foot_pos_base():
    rng = np.random.default_rng(3)
    nbody, nsite, base = 4, 6, 2
    site_id = np.array([5, 1, 3])
    xpos = rng.normal(size=(NWORLD, nbody, 3))
    xquat = rng.normal(size=(NWORLD, nbody, 4))
    xquat /= np.linalg.norm(xquat, axis=2, keepdims=True)
    site_xpos = rng.normal(size=(NWORLD, nsite, 3))
    feet = FootPosBase(NWORLD, base_bodyid=base, foot_siteid=site_id)
    feet.compute(
        wp.array(xpos.astype(np.float32), dtype=wp.vec3),
        wp.array(xquat.astype(np.float32), dtype=wp.quat),
        wp.array(site_xpos.astype(np.float32), dtype=wp.vec3),
    )
    assert feet.foot_pos_torch.shape == (NWORLD, 3, 3)
    for i, s in enumerate(site_id):
        ref = quat_rot_inv(xquat[:, base], site_xpos[:, s] - xpos[:, base])
        np.testing.assert_allclose(feet.foot_pos_torch.numpy()[:, i], ref, atol=1e-5)


def test_bad_indices_are_rejected():
    with pytest.raises(ValueError, match="joint_dofadr"):
        ControllerObs(
            2,
            base_qposadr=0,
            base_dofadr=0,
            joint_qposadr=[7, 8],
            joint_dofadr=[6],
            default_joint_pos=np.zeros(2),
            ncmd=9,
        )
    with pytest.raises(ValueError, match="obs_scale"):
        ControllerObs(
            2,
            base_qposadr=0,
            base_dofadr=0,
            joint_qposadr=[7, 8],
            joint_dofadr=[6, 7],
            default_joint_pos=np.zeros(2),
            ncmd=9,
            obs_scale=np.ones(3),
        )
