"""kernels/rewards.py: every Table III term, the dt-weighted sum, episode sums, reset and termination."""

import dataclasses

import numpy as np
import pytest
import warp as wp

from kernels.rewards import (
    REWARD_TERMS,
    ControllerReward,
    ControllerRewardConfig,
    Termination,
    TerminationConfig,
)

NWORLD = 6
NJ = 4
BASE_QADR, BASE_DADR = 0, 0
JOINT_QADR = np.array([7, 9, 8, 10])
JOINT_DADR = np.array([6, 8, 7, 9])
NQ, NV, NU, NSENSOR, NFOOT = 11, 10, 5, 6, 4


def quat_rot_inv(q, v):
    w, x, y, z = q.T
    u = np.stack([x, y, z], -1)
    # v' = v + 2 u x (u x v) - 2 w (u x v): inverse rotation of v by unit q
    t = np.cross(u, v)
    return v - 2 * w[:, None] * t + 2 * np.cross(u, t)


def f32(a, dtype=float):
    return wp.array(np.asarray(a, np.float32), dtype=dtype)


class State:
    def __init__(self, rng):
        self.qpos = rng.normal(size=(NWORLD, NQ))
        q = rng.normal(size=(NWORLD, 4))
        self.quat = q / np.linalg.norm(q, axis=1, keepdims=True)
        self.qpos[:, 3:7] = self.quat
        self.qvel = rng.normal(size=(NWORLD, NV))
        self.foot_pos = rng.normal(scale=0.1, size=(NWORLD, NFOOT, 3))
        self.command = rng.normal(scale=0.3, size=(NWORLD, 9))
        self.command[:, 3:9] = self.foot_pos[:, [2, 0]].reshape(NWORLD, 6) + rng.normal(
            scale=0.05, size=(NWORLD, 6)
        )
        self.sensordata = rng.uniform(0.0, 2.0, size=(NWORLD, NSENSOR))
        self.actuator_force = rng.normal(scale=10.0, size=(NWORLD, NU))
        self.action = rng.normal(size=(NWORLD, NJ))
        self.last_action = rng.normal(size=(NWORLD, NJ))

    def wp_args(self):
        return (
            f32(self.qpos),
            f32(self.qvel),
            f32(self.foot_pos, wp.vec3),
            f32(self.command),
            f32(self.sensordata),
            f32(self.actuator_force),
            f32(self.action),
            f32(self.last_action),
        )


TRACKED = np.array([2, 0])
LIFT_ADR = np.array([4, 1])
ACT_ID = np.array([0, 2, 4])
DEFAULT_Q = np.array([0.1, -0.2, 0.3, 0.0])
JOINT_W = np.array([1.0, 0.0, 2.0, 1.0])


def ref_terms(s: State, prev_qvel: np.ndarray, cfg: ControllerRewardConfig) -> np.ndarray:
    v = quat_rot_inv(s.quat, s.qvel[:, 0:3])
    g = quat_rot_inv(s.quat, np.tile([0.0, 0.0, -1.0], (NWORLD, 1)))
    ep = s.command[:, 3:9].reshape(NWORLD, 2, 3) - s.foot_pos[:, TRACKED]
    qd = s.qvel[:, JOINT_DADR]
    terms = {
        "r_tracking_xy": np.exp(-np.sum((s.command[:, 0:2] - v[:, 0:2]) ** 2, 1) / cfg.sigma_xy),
        "r_tracking_z": np.exp(-((s.command[:, 2] - s.qvel[:, 5]) ** 2) / cfg.sigma_z),
        "r_tracking_p": np.exp(-np.sum(ep**2, 2) / cfg.sigma_p).sum(1),
        "r_leg_lift": (s.sensordata[:, LIFT_ADR] < cfg.f_lift).sum(1),
        "r_joint_deviation": (JOINT_W * (s.qpos[:, JOINT_QADR] - DEFAULT_Q) ** 2).sum(1),
        "r_joint_acc": (((qd - prev_qvel) / cfg.dt) ** 2).sum(1),
        "r_torque": (s.actuator_force[:, ACT_ID] ** 2).sum(1),
        "r_action_rate": ((s.action - s.last_action) ** 2).sum(1),
        "r_velocity_penalty": v[:, 2] ** 2,
        "r_orientation": g[:, 0] ** 2 + g[:, 1] ** 2,
    }
    return np.stack([terms[name] for name in REWARD_TERMS], axis=1)


def make_reward(cfg):
    return ControllerReward(
        NWORLD,
        cfg,
        base_qposadr=BASE_QADR,
        base_dofadr=BASE_DADR,
        joint_qposadr=JOINT_QADR,
        joint_dofadr=JOINT_DADR,
        default_joint_pos=DEFAULT_Q,
        tracked_foot=TRACKED,
        lift_touch_adr=LIFT_ADR,
        actuator_id=ACT_ID,
        joint_weight=JOINT_W,
    )


def test_config_matches_table3():
    cfg = ControllerRewardConfig()
    np.testing.assert_allclose(cfg.weights(), [2, 1, 2, 0.5, -0.3, -2.5e-7, -1e-5, -0.03, -2, -20], rtol=1e-6)
    assert cfg.dt == 0.02 and len(REWARD_TERMS) == 10


def test_terms_sum_episode_sums_and_reset():
    cfg = ControllerRewardConfig()
    w = cfg.weights().astype(np.float64)
    rew = make_reward(cfg)
    rng = np.random.default_rng(4)

    s1 = State(rng)
    rew.compute(*s1.wp_args())
    t1 = ref_terms(s1, np.zeros((NWORLD, NJ)), cfg)  # prev_qvel starts at zero
    np.testing.assert_allclose(rew.terms_torch.numpy(), t1, rtol=2e-4, atol=1e-5)
    np.testing.assert_allclose(rew.reward_torch.numpy(), (t1 * w * cfg.dt).sum(1), rtol=2e-4, atol=1e-5)

    s2 = State(rng)
    rew.compute(*s2.wp_args())
    t2 = ref_terms(s2, s1.qvel[:, JOINT_DADR], cfg)  # prev_qvel was updated by the first call
    np.testing.assert_allclose(rew.terms_torch.numpy(), t2, rtol=2e-4, atol=1e-5)
    np.testing.assert_allclose(rew.episode_sum_torch.numpy(), (t1 + t2) * w * cfg.dt, rtol=2e-4, atol=1e-5)
    np.testing.assert_allclose(
        rew.episode_sum_torch.numpy().sum(1),
        (t1 * w * cfg.dt).sum(1) + rew.reward.numpy(),
        rtol=2e-4,
        atol=1e-5,
    )

    mask = np.array([1, 0, 0, 1, 0, 1], np.int32)
    s3 = State(rng)
    before = rew.episode_sum.numpy().copy()
    rew.reset(wp.array(mask, dtype=int), f32(s3.qvel))
    after = rew.episode_sum.numpy()
    np.testing.assert_array_equal(after[mask == 1], 0.0)
    np.testing.assert_array_equal(after[mask == 0], before[mask == 0])
    prev = rew.prev_qvel.numpy()
    np.testing.assert_allclose(prev[mask == 1], s3.qvel[mask == 1][:, JOINT_DADR], atol=1e-6)
    np.testing.assert_allclose(prev[mask == 0], s2.qvel[mask == 0][:, JOINT_DADR], atol=1e-6)


def test_only_positive_and_custom_dt():
    cfg = dataclasses.replace(ControllerRewardConfig(), dt=0.01, only_positive=True, w_orientation=-1e4)
    rew = make_reward(cfg)
    s = State(np.random.default_rng(5))
    rew.compute(*s.wp_args())
    t = ref_terms(s, np.zeros((NWORLD, NJ)), cfg)
    raw = (t * cfg.weights() * cfg.dt).sum(1)
    assert (raw < 0).any()
    np.testing.assert_allclose(rew.reward.numpy(), np.maximum(raw, 0.0), rtol=2e-4, atol=1e-5)
    np.testing.assert_allclose(rew.episode_sum.numpy(), t * cfg.weights() * cfg.dt, rtol=2e-4, atol=1e-4)


def test_termination():
    cfg = TerminationConfig(min_base_height=0.15, max_gravity_xy=0.5, max_episode_steps=100)
    term = Termination(4, cfg, base_qposadr=0)
    qpos = np.zeros((4, 7), np.float32)
    qpos[:, 2] = [0.3, 0.1, 0.3, 0.3]  # world 1 too low
    tilt = np.array([0.0, 0.0, 0.7, 0.2])  # rotation about x; world 2 tilted: |g_xy| = sin(0.7) > 0.5
    qpos[:, 3] = np.cos(tilt / 2)
    qpos[:, 4] = np.sin(tilt / 2)
    steps = wp.array(np.array([5, 5, 5, 100], np.int32), dtype=int)  # world 3 times out
    term.compute(wp.array(qpos, dtype=float), steps)
    np.testing.assert_array_equal(term.done.numpy(), [0, 1, 1, 1])
    np.testing.assert_array_equal(term.timeout.numpy(), [0, 0, 0, 1])


def test_bad_inputs_are_rejected():
    cfg = ControllerRewardConfig()
    with pytest.raises(ValueError, match="joint_weight"):
        ControllerReward(
            2,
            cfg,
            base_qposadr=0,
            base_dofadr=0,
            joint_qposadr=[7],
            joint_dofadr=[6],
            default_joint_pos=[0.0],
            tracked_foot=[0],
            lift_touch_adr=[0],
            actuator_id=[0],
            joint_weight=[1.0, 1.0],
        )
    with pytest.raises(ValueError, match="tracked_foot"):
        ControllerReward(
            2,
            cfg,
            base_qposadr=0,
            base_dofadr=0,
            joint_qposadr=[7],
            joint_dofadr=[6],
            default_joint_pos=[0.0],
            tracked_foot=[-1],
            lift_touch_adr=[0],
            actuator_id=[0],
        )
