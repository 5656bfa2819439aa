"""The kernels/ package driven by a different robot: a 12-joint quadruped simulated with mujoco_warp.

Every index (free joint, joints, base body, foot sites, touch sensors, actuators) comes from the
quadruped's MjModel, so nothing Daisy-specific can hide in the kernels.
"""

from pathlib import Path

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import warp as wp

from kernels.commands import CommandConfig, CommandSampler, command_default
from kernels.domain_rand import DR_PARAMS, DomainRandConfig, DomainRandomizer, batch_sizes
from kernels.observations import ControllerObs, FootPosBase, PrivilegedObs
from kernels.rewards import (
    REWARD_TERMS,
    ControllerReward,
    ControllerRewardConfig,
    Termination,
    TerminationConfig,
)

NWORLD = 4
XML = Path(__file__).parent / "assets" / "quadruped.xml"
FEET = ("fl", "fr", "rl", "rr")


def quat_rot_inv(q, v):
    w, u = q[..., :1], q[..., 1:]
    t = np.cross(u, v)
    return v - 2 * w * t + 2 * np.cross(u, t)


@pytest.fixture(scope="module")
def sim():
    mjm = mujoco.MjModel.from_xml_path(str(XML))
    mjd = mujoco.MjData(mjm)
    mujoco.mj_resetDataKeyframe(mjm, mjd, 0)
    mujoco.mj_forward(mjm, mjd)
    m = mjw.put_model(mjm, batch_sizes=batch_sizes(NWORLD))
    d = mjw.put_data(mjm, mjd, nworld=NWORLD, nconmax=64, njmax=256)

    name = lambda obj, n: mujoco.mj_name2id(mjm, obj, n)  # noqa: E731
    root = name(mujoco.mjtObj.mjOBJ_JOINT, "root")
    hinges = [j for j in range(mjm.njnt) if mjm.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    idx = dict(
        base_qposadr=int(mjm.jnt_qposadr[root]),
        base_dofadr=int(mjm.jnt_dofadr[root]),
        joint_qposadr=mjm.jnt_qposadr[hinges],
        joint_dofadr=mjm.jnt_dofadr[hinges],
        base_bodyid=name(mujoco.mjtObj.mjOBJ_BODY, "trunk"),
        foot_siteid=np.array([name(mujoco.mjtObj.mjOBJ_SITE, f + "_foot") for f in FEET]),
        touch_adr=np.array([mjm.sensor_adr[name(mujoco.mjtObj.mjOBJ_SENSOR, f + "_touch")] for f in FEET]),
        default_q=mjm.key_qpos[0][mjm.jnt_qposadr[hinges]],
    )

    dr = DomainRandomizer(m, NWORLD, DomainRandConfig(seed=1), com_bodyid=idx["base_bodyid"])
    dr.randomize(wp.array(np.ones(NWORLD, np.int32), dtype=int))

    rng = np.random.default_rng(0)
    qvel = np.tile(mjd.qvel, (NWORLD, 1))
    qvel[:, :6] += rng.normal(scale=0.3, size=(NWORLD, 6))  # the worlds differ
    d.qvel.assign(qvel.astype(np.float32))
    for _ in range(60):
        mjw.step(m, d)
    return mjm, m, d, idx, dr


def test_quadruped_observations(sim):
    mjm, m, d, idx, dr = sim
    nj, ncmd = 12, 9
    obs = ControllerObs(
        NWORLD,
        base_qposadr=idx["base_qposadr"],
        base_dofadr=idx["base_dofadr"],
        joint_qposadr=idx["joint_qposadr"],
        joint_dofadr=idx["joint_dofadr"],
        default_joint_pos=idx["default_q"],
        ncmd=ncmd,
    )
    last_action = np.random.default_rng(1).normal(size=(NWORLD, nj)).astype(np.float32)
    command = np.random.default_rng(2).normal(size=(NWORLD, ncmd)).astype(np.float32)
    obs.compute(d.qpos, d.qvel, wp.array(last_action, dtype=float), wp.array(command, dtype=float))
    assert obs.obs_torch.shape == (NWORLD, 6 + 3 * nj + ncmd)

    qpos, qvel = d.qpos.numpy(), d.qvel.numpy()
    quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    grav = quat_rot_inv(quat, np.array([0.0, 0.0, -1.0]))
    ref = np.concatenate(
        [qvel[:, 3:6], grav, qpos[:, 7:] - idx["default_q"], qvel[:, 6:], last_action, command], 1
    )
    np.testing.assert_allclose(obs.obs_torch.numpy(), ref, atol=1e-5)
    assert np.all(grav[:, 2] < -0.9)  # standing upright

    feet = FootPosBase(NWORLD, base_bodyid=idx["base_bodyid"], foot_siteid=idx["foot_siteid"])
    feet.compute(d.xpos, d.xquat, d.site_xpos)
    b = idx["base_bodyid"]
    xpos, xquat, site = d.xpos.numpy(), d.xquat.numpy(), d.site_xpos.numpy()
    ref_feet = quat_rot_inv(xquat[:, b, None], site[:, idx["foot_siteid"]] - xpos[:, b, None])
    np.testing.assert_allclose(feet.foot_pos_torch.numpy(), ref_feet, atol=1e-5)
    fp = feet.foot_pos_torch.numpy()
    assert np.all(fp[:, :, 2] < -0.15)  # feet below the trunk
    np.testing.assert_array_less(0.0, fp[:, [0, 2], 1] - fp[:, [1, 3], 1])  # left feet left of right feet

    priv = PrivilegedObs(
        NWORLD,
        base_qposadr=idx["base_qposadr"],
        base_dofadr=idx["base_dofadr"],
        foot_touch_adr=idx["touch_adr"],
        nparam=len(DR_PARAMS),
    )
    priv.compute(d.qpos, d.qvel, d.sensordata, dr.params)
    touch = d.sensordata.numpy()[:, idx["touch_adr"]]
    ref_priv = np.concatenate(
        [quat_rot_inv(quat, qvel[:, :3]), qpos[:, 2:3], (touch > 1.0).astype(float), dr.params.numpy()], 1
    )
    np.testing.assert_allclose(priv.priv_torch.numpy(), ref_priv, atol=1e-5)
    assert touch.sum(1).min() > 0.5 * 9.81 * mjm.body_subtreemass[1] * 0.9  # feet carry the weight


def test_quadruped_rewards_commands_termination(sim):
    mjm, m, d, idx, dr = sim
    nj = 12
    feet = FootPosBase(NWORLD, base_bodyid=idx["base_bodyid"], foot_siteid=idx["foot_siteid"])
    feet.compute(d.xpos, d.xquat, d.site_xpos)

    cmd = CommandSampler(
        NWORLD, CommandConfig(seed=3), cmd_default=command_default(feet.foot_pos.numpy()[0, :2])
    )
    cmd.resample(wp.array(np.ones(NWORLD, np.int32), dtype=int))
    c = cmd.command.numpy()
    assert c.shape == (NWORLD, 9) and np.all(c[:, 7] < c[:, 4] - 0.15)

    cfg = ControllerRewardConfig()
    rew = ControllerReward(
        NWORLD,
        cfg,
        base_qposadr=idx["base_qposadr"],
        base_dofadr=idx["base_dofadr"],
        joint_qposadr=idx["joint_qposadr"],
        joint_dofadr=idx["joint_dofadr"],
        default_joint_pos=idx["default_q"],
        tracked_foot=[0, 1],
        lift_touch_adr=idx["touch_adr"][:2],
        actuator_id=np.arange(mjm.nu),
    )
    rew.reset(wp.array(np.ones(NWORLD, np.int32), dtype=int), d.qvel)
    rng = np.random.default_rng(4)
    action = rng.normal(size=(NWORLD, nj)).astype(np.float32)
    last_action = rng.normal(size=(NWORLD, nj)).astype(np.float32)
    prev_qd = d.qvel.numpy()[:, 6:].copy()
    mjw.step(m, d)
    feet.compute(d.xpos, d.xquat, d.site_xpos)
    rew.compute(
        d.qpos,
        d.qvel,
        feet.foot_pos,
        cmd.command,
        d.sensordata,
        d.actuator_force,
        wp.array(action, dtype=float),
        wp.array(last_action, dtype=float),
    )

    qpos, qvel = d.qpos.numpy(), d.qvel.numpy()
    quat = qpos[:, 3:7] / np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    v = quat_rot_inv(quat, qvel[:, :3])
    g = quat_rot_inv(quat, np.array([0.0, 0.0, -1.0]))
    ep = c[:, 3:9].reshape(NWORLD, 2, 3) - feet.foot_pos.numpy()[:, :2]
    touch = d.sensordata.numpy()[:, idx["touch_adr"][:2]]
    ref = {
        "r_tracking_xy": np.exp(-np.sum((c[:, :2] - v[:, :2]) ** 2, 1) / cfg.sigma_xy),
        "r_tracking_z": np.exp(-((c[:, 2] - qvel[:, 5]) ** 2) / cfg.sigma_z),
        "r_tracking_p": np.exp(-np.sum(ep**2, 2) / cfg.sigma_p).sum(1),
        "r_leg_lift": (touch < cfg.f_lift).sum(1),
        "r_joint_deviation": ((qpos[:, 7:] - idx["default_q"]) ** 2).sum(1),
        "r_joint_acc": (((qvel[:, 6:] - prev_qd) / cfg.dt) ** 2).sum(1),
        "r_torque": (d.actuator_force.numpy() ** 2).sum(1),
        "r_action_rate": ((action - last_action) ** 2).sum(1),
        "r_velocity_penalty": v[:, 2] ** 2,
        "r_orientation": g[:, 0] ** 2 + g[:, 1] ** 2,
    }
    ref = np.stack([ref[k] for k in REWARD_TERMS], 1)
    np.testing.assert_allclose(rew.terms_torch.numpy(), ref, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(
        rew.reward_torch.numpy(), (ref * cfg.weights() * cfg.dt).sum(1), rtol=1e-4, atol=1e-6
    )
    np.testing.assert_allclose(
        rew.episode_sum_torch.numpy(), ref * cfg.weights() * cfg.dt, rtol=1e-4, atol=1e-6
    )

    term = Termination(NWORLD, TerminationConfig(), base_qposadr=idx["base_qposadr"])
    term.compute(d.qpos, wp.array(np.array([0, 10, 999, 1000], np.int32), dtype=int))
    np.testing.assert_array_equal(term.done.numpy(), [0, 0, 0, 1])
    np.testing.assert_array_equal(term.timeout.numpy(), [0, 0, 0, 1])


def test_randomized_gains_reach_the_physics(sim):
    mjm, m, d, idx, dr = sim
    p = dr.params.numpy()
    kp, kd = mjm.actuator_gainprm[:, 0], -mjm.actuator_biasprm[:, 2]
    s_kp, s_kd = p[:, DR_PARAMS.index("kp_scale"), None], p[:, DR_PARAMS.index("kd_scale"), None]
    force = kp * s_kp * (d.ctrl.numpy() - d.actuator_length.numpy()) - kd * s_kd * d.actuator_velocity.numpy()
    np.testing.assert_allclose(d.actuator_force.numpy(), force, rtol=1e-4, atol=1e-4)
    assert np.ptp(p[:, DR_PARAMS.index("kp_scale")]) > 0.0
