"""PPO's update runs s_t and L2C2's virtual state s_bar through each network in one stacked pass
(helom.rl.ppo.forward_with_virtual): it must train exactly as two separate passes do."""

from __future__ import annotations

import copy

import pytest
import torch
from tiny_ppo import DIMS, synthetic_rollout, tiny_planner_ppo

import helom.rl.ppo as ppo_mod
from helom.rl import PPO, ActorCritic, CriticConfig, planner_config


def _two_passes(model, obs, bar, actor_extra=None):
    """The reference: s_t and s_bar through each network one after the other."""
    a = model.actor_obs_key
    return (
        model.action_mean(obs[a], actor_extra),
        model.values(obs),
        model.action_mean(bar[a], actor_extra),
        model.values(bar),
    )


def _ppo() -> PPO:
    ppo = tiny_planner_ppo()
    synthetic_rollout(ppo, torch.Generator().manual_seed(1))
    return ppo


def test_batched_virtual_pass_trains_as_two_passes(monkeypatch):
    base = _ppo()
    runs = {}
    for name, fwd in (("batched", ppo_mod.forward_with_virtual), ("two_passes", _two_passes)):
        monkeypatch.setattr(ppo_mod, "forward_with_virtual", fwd)
        p = copy.deepcopy(base)
        torch.manual_seed(123)  # the mini-batch order and L2C2's u
        stats = p.update()
        runs[name] = (stats, {k: v.clone() for k, v in p.actor_critic.state_dict().items()})
    (s_b, w_b), (s_t, w_t) = runs["batched"], runs["two_passes"]
    assert s_b["L_smooth"] > 0
    for k in ("surrogate", "value", "L_smooth", "L_smooth_pi", "L_smooth_V", "kl"):
        assert s_b[k] == pytest.approx(s_t[k], rel=1e-5, abs=1e-9), k
    moved = 0
    for k in w_b:
        torch.testing.assert_close(w_b[k], w_t[k], rtol=1e-5, atol=1e-6)
        moved += int(not torch.equal(w_b[k], base.actor_critic.state_dict()[k]))
    assert moved > 0  # the update did train


def test_forward_with_virtual_splits_both_states_and_holds_the_extra_input():
    cfg = planner_config(critics=[CriticConfig(name="a")])
    model = ActorCritic(cfg.model, DIMS, 3, extra_dim=4)
    g = torch.Generator().manual_seed(2)
    obs = {k: torch.randn(5, d, generator=g) for k, d in DIMS.items()}
    bar = {k: torch.randn(5, d, generator=g) for k, d in DIMS.items()}
    extra = torch.randn(5, 4, generator=g)
    got = ppo_mod.forward_with_virtual(model, obs, bar, extra)
    want = _two_passes(model, obs, bar, extra)
    for a, b in zip(got, want, strict=True):
        assert a.shape == b.shape
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-6)
