"""Unit tests of the RL building blocks."""

from __future__ import annotations

import pytest
import torch

from helom.rl import (
    ActorCritic,
    CriticConfig,
    EmpiricalNormalizer,
    ModelConfig,
    ObservationHistory,
    RolloutStorage,
    RunnerConfig,
    compute_gae,
    config_from_dict,
    config_to_dict,
    controller_config,
    l2c2_smoothness_loss,
    planner_config,
)


def test_gae_matches_hand_computed_reference():
    # One env, T = 3, done after step 1; gamma 0.9, lambda 0.8, V(s_3) = 2.
    #   t=2: delta = 3 + 0.9*2.0 - 1.5 = 3.3                      A2 = 3.3
    #   t=1: done  -> delta = 2 - 1.0 = 1.0                         A1 = 1.0
    #   t=0: delta = 1 + 0.9*1.0 - 0.5 = 1.4,  A0 = 1.4 + 0.72*1.0 = 2.12
    rewards = torch.tensor([[1.0], [2.0], [3.0]])
    values = torch.tensor([[0.5], [1.0], [1.5]])
    dones = torch.tensor([[False], [True], [False]])
    last = torch.tensor([2.0])
    returns, adv = compute_gae(rewards, values, dones, last, gamma=0.9, lam=0.8)
    torch.testing.assert_close(adv, torch.tensor([[2.12], [1.0], [3.3]]))
    torch.testing.assert_close(returns, torch.tensor([[2.62], [2.0], [4.8]]))


def test_gae_lambda_one_is_discounted_return_and_shapes_per_critic():
    g = torch.Generator().manual_seed(0)
    T, N, K = 6, 3, 2
    rewards = torch.rand(T, N, K, generator=g)
    values = torch.rand(T, N, K, generator=g)
    last = torch.rand(N, K, generator=g)
    dones = torch.zeros(T, N, dtype=torch.bool)
    dones[2, 1] = True
    returns, adv = compute_gae(rewards, values, dones, last, gamma=0.95, lam=1.0)
    # lambda = 1: the return is the bootstrapped discounted reward sum, cut at dones.
    ref = torch.zeros(T, N, K)
    for n in range(N):
        nxt = last[n]
        for t in reversed(range(T)):
            nxt = rewards[t, n] + 0.95 * nxt * (0.0 if dones[t, n] else 1.0)
            ref[t, n] = nxt
    torch.testing.assert_close(returns, ref)
    torch.testing.assert_close(adv, ref - values)


def _model(critics: int = 2) -> ActorCritic:
    torch.manual_seed(0)
    cfg = ModelConfig(
        actor_hidden_dims=[16],
        critic_hidden_dims=[16],
        critics=[CriticConfig(f"c{i}") for i in range(critics)],
    )
    return ActorCritic(cfg, {"policy": 5, "critic": 7}, num_actions=3)


def test_l2c2_zero_for_identical_states_positive_otherwise():
    model = _model()
    obs = {"policy": torch.randn(32, 5), "critic": torch.randn(32, 7)}
    valid = torch.ones(32, dtype=torch.bool)
    L_smooth, D_pi, D_V = l2c2_smoothness_loss(model, obs, obs, valid, lambda_pi=1.0, lambda_V=0.1)
    assert L_smooth.item() == 0.0 and D_pi.item() == 0.0 and D_V.item() == 0.0
    nxt = {k: v + 0.5 * torch.randn_like(v) for k, v in obs.items()}
    L_smooth, D_pi, D_V = l2c2_smoothness_loss(model, obs, nxt, valid, lambda_pi=1.0, lambda_V=0.1)
    assert L_smooth.item() > 0 and D_pi.item() > 0 and D_V.item() > 0
    torch.testing.assert_close(L_smooth, D_pi + 0.1 * D_V)
    L_smooth.backward()
    assert model.actor.mean_net[0].weight.grad.abs().sum() > 0
    # u = 0 puts the virtual state on s_t; samples starting a new episode are ignored.
    zero_u = l2c2_smoothness_loss(model, obs, nxt, valid, 1.0, 0.1, u=torch.zeros(32, 1))[0]
    assert zero_u.item() == 0.0
    masked = l2c2_smoothness_loss(model, obs, nxt, torch.zeros(32, dtype=torch.bool), 1.0, 0.1)[0]
    assert masked.item() == 0.0


def test_history_ring_buffer_order_and_reset_on_done():
    h = ObservationHistory(num_envs=2, history_length=3, obs_dim=1, device="cpu")
    h.reset(torch.tensor([[0.0], [10.0]]))
    for t in (1.0, 2.0, 3.0):
        h.push(torch.tensor([[t], [10.0 + t]]), torch.tensor([False, False]))
    assert h.get()[:, :, 0].tolist() == [[1.0, 2.0, 3.0], [11.0, 12.0, 13.0]]
    h.push(torch.tensor([[4.0], [-1.0]]), torch.tensor([False, True]))
    assert h.get()[:, :, 0].tolist() == [[2.0, 3.0, 4.0], [-1.0, -1.0, -1.0]]
    h2 = ObservationHistory(2, 3, 1, "cpu")
    h2.load_state_dict(h.state_dict())
    assert torch.equal(h2.get(), h.get())
    with pytest.raises(ValueError, match=r"\(2, 1\)"):
        h.push(torch.zeros(3, 1))


def test_normalizer_matches_batch_statistics_and_round_trips():
    g = torch.Generator().manual_seed(0)
    data = [torch.randn(n, 4, generator=g) * 3 + 2 for n in (7, 50, 1, 20)]
    norm = EmpiricalNormalizer(4)
    for x in data:
        norm.update(x)
    allx = torch.cat(data).double()
    torch.testing.assert_close(norm.mean.double(), allx.mean(0), rtol=0, atol=1e-6)
    torch.testing.assert_close(norm.var.double(), allx.var(0, unbiased=False), rtol=1e-6, atol=1e-6)
    y = norm(allx.float())
    torch.testing.assert_close(y.mean(0), torch.zeros(4), rtol=0, atol=1e-5)
    other = EmpiricalNormalizer(4)
    other.load_state_dict(norm.state_dict())
    assert torch.equal(other(allx.float()), y)
    s, m = norm.scale_and_offset()
    torch.testing.assert_close((allx.float() - m) * s, y)


def test_storage_minibatches_cover_rollout_and_pair_next_obs():
    T, N = 4, 3
    st = RolloutStorage(N, T, {"policy": 2}, num_actions=1, num_critics=1, device="cpu")
    for t in range(T):
        obs = {"policy": torch.full((N, 2), float(t)) + torch.arange(N).view(-1, 1) * 100}
        st.add_policy_step(
            obs, torch.zeros(N, 1), torch.zeros(N), torch.zeros(N, 1), torch.ones(1), torch.zeros(N, 1)
        )
        st.add_env_step(torch.ones(N, 1), torch.zeros(N, dtype=torch.bool))
    st.set_last_obs({"policy": torch.full((N, 2), float(T)) + torch.arange(N).view(-1, 1) * 100})
    st.compute_returns(torch.zeros(N, 1), 0.99, 0.95)
    seen = []
    for b in st.mini_batch_generator(num_mini_batches=3, num_epochs=2):
        torch.testing.assert_close(b.next_obs["policy"], b.obs["policy"] + 1.0)
        seen.append(b.obs["policy"][:, 0])
    assert len(seen) == 6
    first_epoch = torch.cat(seen[:3]).sort().values
    assert torch.equal(first_epoch, st.obs["policy"][:T, :, 0].flatten().sort().values)
    with pytest.raises(OverflowError):
        st.add_policy_step(
            obs, torch.zeros(N, 1), torch.zeros(N), torch.zeros(N, 1), torch.ones(1), torch.zeros(N, 1)
        )


def test_config_round_trip_and_validation():
    for cfg in (
        RunnerConfig(),
        controller_config(),
        planner_config([CriticConfig("a"), CriticConfig("b", "priv")]),
    ):
        again = config_from_dict(RunnerConfig, config_to_dict(cfg))
        assert again == cfg
    assert controller_config().estimator.enabled and controller_config().estimator.history_length == 11
    assert planner_config().l2c2.enabled and planner_config().ppo.entropy_coef == 0.005
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['bogus'\]"):
        config_from_dict(RunnerConfig, {"ppo": {"bogus": 1}})
    bad = planner_config([CriticConfig("a"), CriticConfig("a")])
    with pytest.raises(ValueError, match="unique"):
        bad.validate()


def test_model_rejects_missing_obs_key():
    with pytest.raises(KeyError, match="'priv'"):
        ActorCritic(ModelConfig(critics=[CriticConfig(obs_key="priv")]), {"policy": 3, "critic": 4}, 2)
