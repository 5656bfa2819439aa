"""Controller task on Warp's CPU device: observation layout, rewards, resets, exact state restore."""

import dataclasses

import numpy as np
import pytest
import torch

from helom.envs.controller import ControllerEnv, ControllerEnvConfig
from kernels.rewards import REWARD_TERMS


@pytest.fixture(scope="module")
def env() -> ControllerEnv:
    return ControllerEnv(ControllerEnvConfig(num_envs=4, seed=3))


def test_observation_layout(env):
    obs = env.reset()
    assert obs["policy"].shape == (4, 69)
    assert obs["critic"].shape == (4, env.obs_dims["critic"])
    assert obs["estimator_target"].shape == (4, 3)
    # at reset: no previous action, gravity straight down in the base frame (yaw only), command in place
    p = obs["policy"]
    torch.testing.assert_close(p[:, 3:6], torch.tensor([0.0, 0.0, -1.0]).expand(4, 3), atol=1e-5, rtol=0)
    assert torch.all(p[:, 42:60] == 0)
    torch.testing.assert_close(p[:, 60:69], env.commands.command_torch)
    # joint positions relative to default: the home sag under gravity plus the reset noise (0.05 rad)
    sag = env.sim.mjm.key_qpos[0][env.joint_qposadr] - env.default_joint_pos
    assert (p[:, 6:24] - torch.as_tensor(sag, dtype=torch.float32)).abs().max() <= 0.05 + 1e-6


def test_step_rewards_and_episode_sums(env):
    env.reset()
    zeros = torch.zeros(4, 18)
    total = torch.zeros(4)
    for _ in range(10):
        obs, rew, done, extras = env.step(zeros)
        assert torch.isfinite(rew).all() and not done.any()
        total += rew
    # the episode sums are the dt-weighted terms; their row sum is the summed reward
    torch.testing.assert_close(env.reward.episode_sum_torch.sum(1), total, atol=1e-5, rtol=1e-4)
    assert set(extras["episode_sums"]) == set(REWARD_TERMS)
    assert all(float(c) == 0 for _, c in extras["episode_sums"].values())  # nobody finished
    # standing still with default targets: orientation and vertical-velocity penalties are tiny
    col = REWARD_TERMS.index("r_orientation")
    assert env.reward.terms_torch[:, col].abs().max() < 0.01


def test_fall_terminates_and_resets(env):
    env.reset()
    qpos = env.sim.t.qpos
    qpos[1, 2] = 0.05  # world 1: base on the ground
    obs, rew, done, extras = env.step(torch.zeros(4, 18))
    assert done.tolist() == [False, True, False, False]
    assert not extras["time_outs"].any()
    total, count = extras["episode_sums"]["r_orientation"]
    assert float(count) == 1
    # the logged value is world 1's episode sum per second of its (one-step) episode
    # the finished episode is one step long and its terms sum to the reward that step returned
    assert int(env.finished_len_t[1]) == 1
    torch.testing.assert_close(env.finished_sum_t[1].sum(), rew[1], atol=1e-6, rtol=1e-5)
    col = REWARD_TERMS.index("r_orientation")
    torch.testing.assert_close(total, env.finished_sum_t[1, col] / env.dt)
    assert env.sim.t.qpos[1, 2] > 0.15  # reset to the home height
    assert env.episode_step.numpy()[1] == 0


def test_reset_starts_fresh_episodes_after_steps():
    """reset() after some steps: zero previous action in the observation, the time limit counted anew
    (no time-out one step later), and a staggered first episode logs only the steps it took."""
    cfg = ControllerEnvConfig(num_envs=2, seed=5, stagger_episodes=False)
    cfg.termination = dataclasses.replace(cfg.termination, max_episode_steps=4)
    e = ControllerEnv(cfg)
    e.reset()
    for _ in range(3):
        e.step(torch.full((2, 18), 0.2))
    obs = e.reset()
    assert torch.all(obs["policy"][:, 42:60] == 0)
    assert not e.commands.timer.numpy().any()  # commands are held for resample_steps from here
    for k in range(3):
        _, _, done, extras = e.step(torch.zeros(2, 18))
        assert not done.any(), f"time-out {k + 1} steps after reset()"
    _, _, done, extras = e.step(torch.zeros(2, 18))
    assert done.all() and extras["time_outs"].all() and e.finished_len_t.tolist() == [4, 4]

    staggered = ControllerEnv(ControllerEnvConfig(num_envs=2, seed=5))
    staggered.reset()
    start = staggered.episode_step.numpy().copy()
    assert start.any()  # the first episodes start part-way through the time limit
    staggered.sim.t.qpos[:, 2] = 0.05  # both fall on the first step
    _, rew, done, _ = staggered.step(torch.zeros(2, 18))
    assert done.all() and staggered.finished_len_t.tolist() == [1, 1]
    torch.testing.assert_close(staggered.finished_sum_t.sum(1), rew, atol=1e-6, rtol=1e-5)


def test_state_dict_round_trip(env):
    env.reset()
    for _ in range(3):
        env.step(torch.randn(4, 18) * 0.3)
    state = env.state_dict()
    a = torch.randn(4, 18) * 0.3
    ref = [env.step(a)[0]["policy"].clone() for _ in range(3)]
    env.load_state_dict(state)
    again = [env.step(a)[0]["policy"].clone() for _ in range(3)]
    for x, y in zip(ref, again, strict=True):
        torch.testing.assert_close(x, y)


def test_external_commands_are_kept():
    env = ControllerEnv(ControllerEnvConfig(num_envs=2, external_commands=True, domain_rand=False))
    env.reset()
    cmd = torch.tensor([0.3, 0.0, 0.1, *env.default_foot_pos[0], *env.default_foot_pos[1]])
    env.commands.command_torch[:] = cmd
    env.observe()
    for _ in range(3):
        obs, *_ = env.step(torch.zeros(2, 18))
    torch.testing.assert_close(env.commands.command_torch, cmd.expand(2, 9))
    torch.testing.assert_close(obs["policy"][:, 60:69], cmd.expand(2, 9))
    np.testing.assert_allclose(env.default_foot_pos[0, 1], -env.default_foot_pos[1, 1], atol=1e-6)


def test_nonfinite_world_is_ended_reset_and_counted(env):
    """A world whose physics state goes NaN ends its episode (not a time-out), gets zero reward and sums,
    is reset inside the same step, and is reported in extras["nonfinite"]; the others step on."""
    env.reset()
    env.step(torch.zeros(4, 18))
    total0 = int(env.nonfinite_total_t[0])
    env.sim.t.qvel[1, :] = float("nan")
    obs, rew, done, extras = env.step(torch.zeros(4, 18))
    assert extras["nonfinite"].tolist() == [0, 1, 0, 0] and int(env.nonfinite_total_t[0]) == total0 + 1
    assert bool(done[1]) and not bool(extras["time_outs"][1]) and float(rew[1]) == 0.0
    assert torch.isfinite(rew).all() and not done[[0, 2, 3]].any()
    assert torch.isfinite(obs["critic"]).all() and torch.isfinite(env.sim.t.qpos).all()
    assert torch.isfinite(env.finished_sum_t).all() and float(env.finished_sum_t[1].abs().sum()) == 0.0
    assert env.episode_step.numpy()[1] == 0 and env.sim.t.qpos[1, 2] > 0.15  # a fresh episode
    obs, rew, done, extras = env.step(torch.zeros(4, 18))
    assert not extras["nonfinite"].any() and torch.isfinite(obs["policy"]).all()


@pytest.mark.parametrize(
    "device",
    [
        "cpu",
        pytest.param(
            "cuda",
            marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA"),
        ),
    ],
)
def test_graph_steps_match_eager_steps(device, monkeypatch):
    """The step launched from its captured graph (Warp's CPU graphs here, a CUDA graph on a GPU) gives
    the same states as the eager launches, resets included (a 3-step time limit)."""
    runs = []
    for graph in (False, True):
        monkeypatch.setenv("HELOM_CUDA_GRAPH", ("cpu" if device == "cpu" else "1") if graph else "0")
        cfg = ControllerEnvConfig(num_envs=3, seed=2, device=device, stagger_episodes=False)
        cfg.termination = dataclasses.replace(cfg.termination, max_episode_steps=3)
        e = ControllerEnv(cfg)
        assert e.graph_mode == ("graph" if graph else "eager")
        e.reset()
        gen = torch.Generator().manual_seed(4)
        out = []
        for _ in range(5):
            obs, rew, done, _ = e.step((torch.randn(3, 18, generator=gen) * 0.5).to(e.device))
            out.append([t.detach().cpu().clone() for t in (obs["critic"], rew, done, e.sim.t.qpos)])
        assert e.graph_mode == ("graph" if graph else "eager")
        runs.append(out)
    assert any(bool(s[2].all()) for s in runs[0])
    tol = {"rtol": 0, "atol": 0} if device == "cpu" else {"rtol": 1e-5, "atol": 1e-5}
    for xs, ys in zip(*runs, strict=True):
        for x, y in zip(xs, ys, strict=True):
            torch.testing.assert_close(x, y, **tol)
