"""helom.deploy.observation (numpy, from MjData) against the Warp kernel the training env runs."""

import dataclasses

import mujoco
import numpy as np
import pytest
import warp as wp

from helom.deploy.observation import ObservationBuilder, projected_gravity
from helom.deploy.sidecar import COMMAND_LAYOUT, OBS_TERMS, build_sidecar_from_model
from helom.model.daisy import JOINT_NAMES
from helom.model.scene import SceneConfig, build_scene
from kernels.commands import COMMAND_LAYOUT as KERNEL_COMMAND_LAYOUT
from kernels.observations import ControllerObs, controller_obs_size

NSTATE = 6


@pytest.fixture(scope="module")
def mjm():
    return build_scene(SceneConfig(with_object=False))


def warp_controller_obs(mjm, nworld, obs_clip):
    """ControllerObs set up the way helom/envs/controller.py does, independently of the sidecar."""
    obj = mujoco.mjtObj
    root = mjm.body_jntadr[mujoco.mj_name2id(mjm, obj.mjOBJ_BODY, "base")]
    joints = [mujoco.mj_name2id(mjm, obj.mjOBJ_JOINT, j) for j in JOINT_NAMES]
    actuators = [mujoco.mj_name2id(mjm, obj.mjOBJ_ACTUATOR, j) for j in JOINT_NAMES]
    home = mujoco.mj_name2id(mjm, obj.mjOBJ_KEY, "home")
    nj, ncmd = len(joints), len(KERNEL_COMMAND_LAYOUT)
    # the env's ObsScales defaults: ang_vel 0.25, joint_vel 0.05, others 1
    scale = np.asarray(
        [0.25] * 3 + [1.0] * 3 + [1.0] * nj + [0.05] * nj + [1.0] * nj + [1.0] * ncmd, np.float32
    )
    return ControllerObs(
        nworld,
        base_qposadr=int(mjm.jnt_qposadr[root]),
        base_dofadr=int(mjm.jnt_dofadr[root]),
        joint_qposadr=np.array([mjm.jnt_qposadr[j] for j in joints]),
        joint_dofadr=np.array([mjm.jnt_dofadr[j] for j in joints]),
        default_joint_pos=mjm.key_ctrl[home][actuators].astype(np.float32),
        ncmd=ncmd,
        obs_scale=scale,
        obs_clip=obs_clip,
        device="cpu",
    )


def random_states(mjm, rng, n):
    """MjData of the Daisy scene with random base pose, joints, velocities; random a_{t-1} and commands."""
    datas = []
    lo, hi = mjm.jnt_range[1:, 0], mjm.jnt_range[1:, 1]
    for _ in range(n):
        d = mujoco.MjData(mjm)
        d.qpos[0:3] = rng.uniform(-1, 1, 3) + [0, 0, 0.3]
        d.qpos[3:7] = rng.normal(size=4) * rng.uniform(0.9, 1.1)  # not unit: the observation normalizes
        d.qpos[7:] = rng.uniform(lo, hi)
        d.qvel[:] = rng.normal(size=mjm.nv) * 3.0
        datas.append(d)
    last_action = rng.normal(size=(n, mjm.nu)) * 2.0
    command = rng.uniform(-0.6, 0.6, size=(n, len(COMMAND_LAYOUT)))
    return datas, last_action, command


def test_schema_matches_kernels():
    assert COMMAND_LAYOUT == KERNEL_COMMAND_LAYOUT
    assert OBS_TERMS == (
        "base_ang_vel",
        "projected_gravity",
        "joint_pos",
        "joint_vel",
        "last_action",
        "command",
    )


@pytest.mark.parametrize("obs_clip", [0.0, 1.2])
def test_numpy_builder_matches_warp_kernel(mjm, obs_clip):
    rng = np.random.default_rng(7)
    datas, last_action, command = random_states(mjm, rng, NSTATE)
    sidecar = build_sidecar_from_model(mjm, None, action_scale=0.25, action_clip=10.0, obs_clip=obs_clip)
    assert sidecar.obs_dim == controller_obs_size(18, 9) == 69

    kernel = warp_controller_obs(mjm, NSTATE, obs_clip)
    np.testing.assert_array_equal(sidecar.obs_scale_vector(), kernel.obs_scale.numpy())
    np.testing.assert_allclose(sidecar.default_joint_pos, kernel.default_joint_pos.numpy()[0], atol=1e-7)

    def f32(a):
        return wp.array(np.asarray(a, np.float32), dtype=float, device="cpu")

    kernel.compute(f32([d.qpos for d in datas]), f32([d.qvel for d in datas]), f32(last_action), f32(command))
    ref = kernel.obs.numpy()

    builder = ObservationBuilder(mjm, sidecar)
    ours = np.stack([builder.build(d, a, c) for d, a, c in zip(datas, last_action, command, strict=True)])
    assert ours.dtype == np.float32 and ours.shape == (NSTATE, 69)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-5)
    if obs_clip > 0:
        assert np.abs(ours).max() <= obs_clip and (np.abs(ours) == obs_clip).any()


def test_terms_follow_sidecar_order_and_names(mjm):
    """A sidecar with another term order / joint order gives the same quantities, permuted."""
    rng = np.random.default_rng(3)
    (d,), (a,), (c,) = random_states(mjm, rng, 1)
    sc = build_sidecar_from_model(mjm, None, 0.25, 10.0)
    perm = rng.permutation(sc.num_joints)
    sc2 = dataclasses.replace(
        sc,
        observation=tuple(reversed(sc.observation)),
        joint_names=tuple(np.array(sc.joint_names)[perm]),
        default_joint_pos=tuple(np.array(sc.default_joint_pos)[perm]),
    )
    sc2.validate()
    o1 = ObservationBuilder(mjm, sc).build(d, a, c)
    o2 = ObservationBuilder(mjm, sc2).build(d, a[perm], c)
    s1, s2 = sc.obs_slices(), sc2.obs_slices()
    for name in ("base_ang_vel", "projected_gravity", "command"):
        np.testing.assert_array_equal(o1[s1[name]], o2[s2[name]])
    for name in ("joint_pos", "joint_vel", "last_action"):
        np.testing.assert_array_equal(o1[s1[name]][perm], o2[s2[name]])


def test_projected_gravity_convention():
    # MuJoCo (w, x, y, z); rolled +90 deg about x: the base y axis points up, so gravity is along -y
    half = np.sqrt(0.5)
    np.testing.assert_allclose(projected_gravity(np.array([half, half, 0, 0])), [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(projected_gravity(np.array([2.0, 0, 0, 0])), [0, 0, -1], atol=1e-12)
    # pitched nose-down by +90 deg about y: gravity along +x of the base
    np.testing.assert_allclose(projected_gravity(np.array([half, 0, half, 0])), [1, 0, 0], atol=1e-12)


def test_builder_rejects_bad_inputs(mjm):
    sc = build_sidecar_from_model(mjm, None, 0.25, 10.0)
    b = ObservationBuilder(mjm, sc)
    d = mujoco.MjData(mjm)
    with pytest.raises(ValueError, match="command must have shape"):
        b.build(d, np.zeros(18), np.zeros(8))
    with pytest.raises(ValueError, match="last_action must have shape"):
        b.build(d, np.zeros(17), np.zeros(9))
    with pytest.raises(ValueError, match="no joint 'nope'"):
        ObservationBuilder(mjm, dataclasses.replace(sc, joint_names=("nope", *sc.joint_names[1:])))
    with pytest.raises(ValueError, match="not a free joint"):
        ObservationBuilder(mjm, dataclasses.replace(sc, base_joint="L1_J1_base"))
