"""A small planner-shaped PPO (two critics, L2C2 on) and a synthetic rollout for update tests."""

from __future__ import annotations

import dataclasses

import torch

from helom.rl import PPO, ActorCritic, CriticConfig, planner_config

DIMS = {"policy": 7, "critic": 11}
NUM_ENVS, NUM_STEPS, NUM_ACTIONS = 16, 6, 3


def tiny_planner_ppo(**ppo_overrides) -> PPO:
    """planner_config's PPO on [32, 16] networks (seeded), PPOConfig fields overridden by keyword."""
    cfg = planner_config(critics=[CriticConfig(name="a"), CriticConfig(name="b")])
    cfg = dataclasses.replace(
        cfg, model=dataclasses.replace(cfg.model, actor_hidden_dims=[32, 16], critic_hidden_dims=[32, 16])
    )
    assert cfg.l2c2.enabled
    torch.manual_seed(0)
    ppo_cfg = dataclasses.replace(cfg.ppo, **ppo_overrides)
    ppo = PPO(ActorCritic(cfg.model, DIMS, NUM_ACTIONS), ppo_cfg, cfg.l2c2)
    ppo.init_storage(NUM_ENVS, NUM_STEPS, DIMS, NUM_ACTIONS)
    return ppo


def synthetic_rollout(ppo: PPO, g: torch.Generator) -> None:
    """Fill the storage: random observations, rewards (two critics) and dones, actions from act()."""
    with torch.no_grad():
        for _ in range(NUM_STEPS):
            obs = {k: torch.randn(NUM_ENVS, d, generator=g) for k, d in DIMS.items()}
            ppo.act(obs)
            ppo.process_env_step(
                torch.randn(NUM_ENVS, 2, generator=g) * 0.1, torch.rand(NUM_ENVS, generator=g) < 0.1
            )
        ppo.compute_returns({k: torch.randn(NUM_ENVS, d, generator=g) for k, d in DIMS.items()})
