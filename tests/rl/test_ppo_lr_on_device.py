"""The adaptive learning rate kept on the device (PPOConfig.lr_on_device): the same schedule as
rsl_rl's Python float read back after every mini-batch, without the host sync; one tensor the fused
Adam reads, never rebound; checkpoints that load into either mode."""

from __future__ import annotations

import copy

import pytest
import torch
from tiny_ppo import synthetic_rollout, tiny_planner_ppo

from helom.rl import PPO


def _ppo(on_device: bool, desired_kl: float = 1e-4) -> PPO:
    # a small desired KL moves the rate at every mini-batch, both ways once it has fallen
    return tiny_planner_ppo(lr_on_device=on_device, desired_kl=desired_kl, learning_rate=3e-3)


def _rollout(ppo: PPO, seed: int) -> None:
    torch.manual_seed(seed)  # the actions act() samples
    synthetic_rollout(ppo, torch.Generator().manual_seed(seed))


def _train(ppo: PPO, iterations: int = 3) -> list[float]:
    rates = []
    for it in range(iterations):
        _rollout(ppo, it + 1)
        torch.manual_seed(100 + it)  # the mini-batch order and L2C2's u
        rates.append(ppo.update()["learning_rate"])
    return rates


def test_device_rate_follows_the_host_schedule():
    dev, host = _ppo(True), _ppo(False)
    assert isinstance(dev.optimizer.param_groups[0]["lr"], torch.Tensor)
    assert isinstance(host.optimizer.param_groups[0]["lr"], float)
    r_dev, r_host = _train(dev), _train(host)
    assert r_dev == pytest.approx(r_host, rel=1e-5)
    assert len(set(round(r, 12) for r in r_host)) > 1 and r_host[-1] != 3e-3  # the schedule did move
    for k, w in dev.actor_critic.state_dict().items():
        torch.testing.assert_close(w, host.actor_critic.state_dict()[k], rtol=1e-4, atol=1e-5)


def test_the_rate_tensor_is_never_rebound():
    ppo = _ppo(True)
    lr = ppo._lr
    _train(ppo, 1)
    ppo.learning_rate = 5e-4
    ppo.load_state_dict(copy.deepcopy(ppo.state_dict()))
    assert all(g["lr"] is lr for g in ppo.optimizer.param_groups) and ppo._lr is lr
    assert ppo.learning_rate == pytest.approx(5e-4)


@pytest.mark.parametrize("saved_on_device, loaded_on_device", [(True, False), (False, True), (True, True)])
def test_checkpoints_load_into_either_mode(saved_on_device, loaded_on_device):
    src = _ppo(saved_on_device)
    _train(src, 2)
    sd = copy.deepcopy(src.state_dict())
    assert all(isinstance(g["lr"], float) for g in sd["optimizer"]["param_groups"])
    assert all(v["step"].device.type == "cpu" for v in sd["optimizer"]["state"].values())
    dst = _ppo(loaded_on_device)
    dst.load_state_dict(sd)
    assert dst.learning_rate == pytest.approx(src.learning_rate)
    assert all(g.get("fused") == (True if loaded_on_device else None) for g in dst.optimizer.param_groups)
    # both continue the same way from the same checkpoint
    ref = _ppo(saved_on_device)
    ref.load_state_dict(copy.deepcopy(sd))
    assert _train(dst, 1) == pytest.approx(_train(ref, 1), rel=1e-5)
