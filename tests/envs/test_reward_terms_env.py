"""A reward term added to the Controller's table as one entry reaches the env's reward and its logs.

The same seed and actions drive ControllerEnv twice, once with Table III alone and once with a toy
term appended (2 worlds, CPU): the toy term does not touch the dynamics, so the reward differs by
exactly its weighted value and the episode log gains its name with the per-second episode average.
"""

import dataclasses

import torch
import warp as wp

from helom.envs.controller import ControllerEnv, ControllerEnvConfig
from kernels.reward_table import RewardTerm
from kernels.rewards import CONTROLLER_TERMS, REWARD_TERMS

STEPS = 3


@wp.kernel
def r_base_height(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    base_qposadr: int,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """The base height (a toy term)."""
    worldid = wp.tid()
    terms_out[worldid, term_col] = qpos_in[worldid, base_qposadr + 2]


def _run(terms):
    cfg = ControllerEnvConfig(num_envs=2, seed=2, stagger_episodes=False)
    cfg.termination = dataclasses.replace(cfg.termination, max_episode_steps=STEPS)
    env = ControllerEnv(cfg, reward_terms=terms)
    env.reset()
    rewards, heights = [], []
    for _ in range(STEPS):
        _, rew, done, extras = env.step(torch.zeros(2, env.num_actions))
        rewards.append(rew.clone())
        heights.append(env.reward.terms_torch[:, -1].clone())
    assert done.all() and extras["time_outs"].all()  # both episodes end at the last step
    return env, torch.stack(rewards), torch.stack(heights), extras["episode_sums"]


def test_added_term_is_computed_weighted_and_logged():
    toy = RewardTerm("r_base_height", r_base_height, 0.5, ("qpos", "base_qposadr"))
    base_env, base_rew, _, base_log = _run(CONTROLLER_TERMS)
    env, rew, height, log = _run((*CONTROLLER_TERMS, toy))
    assert env.reward.names == (*REWARD_TERMS, "r_base_height")
    assert (height > 0.15).all()  # standing: the toy column holds the base height
    dt = env.cfg.rewards.dt
    torch.testing.assert_close(rew - base_rew, 0.5 * dt * height, atol=1e-6, rtol=1e-5)
    assert list(log) == [*REWARD_TERMS, "r_base_height"]
    total, count = log["r_base_height"]
    assert float(count) == 2
    # per-second average of each finished episode, summed over the worlds (the runner divides by count)
    torch.testing.assert_close(total, (0.5 * dt * height).sum() / (STEPS * env.dt), atol=1e-6, rtol=1e-5)
    for name in REWARD_TERMS:  # the table's own terms log as before
        torch.testing.assert_close(log[name][0], base_log[name][0])
