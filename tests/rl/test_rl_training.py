"""End-to-end learning tests on the toy point-mass env (CPU, seeded)."""

from __future__ import annotations

import pytest
import torch
from toy_env import PointMassEnv, shrink

from helom.rl import CriticConfig, OnPolicyRunner, RunnerConfig, controller_config, planner_config

ITERS = 30


def _improvement(metrics: list[dict]) -> tuple[float, float]:
    rewards = [m["Train/mean_reward"] for m in metrics]
    return rewards[0], sum(rewards[-5:]) / 5


def _train_ppo(flip_advantages: bool = False) -> tuple[float, float]:
    env = PointMassEnv(64, observe_velocity=True, seed=0)
    runner = OnPolicyRunner(env, shrink(RunnerConfig(seed=0)))
    if flip_advantages:
        # A broken PPO (ascends the wrong way) must fail the same criterion: it keeps the margin honest.
        runner.alg.advantage_weights.neg_()
    return _improvement(runner.learn(ITERS))


def _passes(first: float, last: float) -> bool:
    return last > first + 0.3 and last > 0.55


def test_ppo_improves_mean_reward():
    first, last = _train_ppo()
    assert _passes(first, last), f"mean reward {first:.3f} -> {last:.3f}"


def test_broken_ppo_fails_the_margin():
    first, last = _train_ppo(flip_advantages=True)
    assert not _passes(first, last), f"sign-flipped PPO still 'improved' {first:.3f} -> {last:.3f}"


def _r2(pred: torch.Tensor, target: torch.Tensor) -> float:
    return 1.0 - ((pred - target).square().sum() / (target - target.mean(0)).square().sum()).item()


def test_estimator_learns_velocity_from_history():
    env = PointMassEnv(64, observe_velocity=False, seed=0)
    runner = OnPolicyRunner(env, shrink(controller_config(seed=0)))
    est = runner.alg.estimator
    initial = {k: v.clone() for k, v in est.state_dict().items()}
    metrics = runner.learn(ITERS)

    # Velocity error on the last rollout, trained vs initial estimator (same data, same normalization).
    st = runner.alg.storage
    hist = runner.alg.estimator_input(st.history.flatten(0, 1))
    target = st.obs["estimator_target"][: st.num_steps].flatten(0, 1)[:, :2]
    with torch.no_grad():
        v_trained = est.encode(hist)[0][:, :2]
        est.load_state_dict(initial)
        v_initial = est.encode(hist)[0][:, :2]
    mse_trained = (v_trained - target).square().mean().item()
    mse_initial = (v_initial - target).square().mean().item()
    r2_trained = _r2(v_trained, target)
    # Compared on the same data: the logged training MSE alone is confounded by the policy speeding up.
    assert mse_trained < 0.3 * mse_initial, (
        f"velocity MSE initial {mse_initial:.4f}, trained {mse_trained:.4f}"
    )
    assert r2_trained > 0.6, f"R^2 of v_t after training: {r2_trained:.3f}"
    first, last = _improvement(metrics)
    assert last > first + 0.25, f"controller-style run: mean reward {first:.3f} -> {last:.3f}"


def test_planner_setup_trains_with_two_critics_and_l2c2():
    env = PointMassEnv(64, observe_velocity=True, seed=0, reward_groups=2)
    critics = [
        CriticConfig("tracking", description="return of the velocity-tracking reward"),
        CriticConfig("effort", advantage_weight=0.5, description="return of the action-effort penalty"),
    ]
    runner = OnPolicyRunner(env, shrink(planner_config(critics, seed=0)))
    metrics = runner.learn(20)
    assert runner.alg.actor_critic.num_critics == 2
    assert all(m["Loss/L_smooth"] > 0 for m in metrics)
    assert {"Loss/value_tracking", "Loss/value_effort", "Train/mean_reward_effort"} <= set(metrics[-1])
    first, last = _improvement(metrics)
    assert last > first + 0.2, f"planner-style run: mean reward {first:.3f} -> {last:.3f}"


def test_rewards_shape_must_match_critics():
    env = PointMassEnv(8, observe_velocity=True, seed=0, reward_groups=1)
    cfg = shrink(planner_config([CriticConfig("a"), CriticConfig("b")], seed=0))
    cfg.num_steps_per_env = 4
    runner = OnPolicyRunner(env, cfg)
    with pytest.raises(ValueError, match=r"2 critic\(s\)"):
        runner.learn(1)
