"""helom/rl/nonfinite.py: rows with NaN/Inf are zeroed and ended per step on the device, counted per
iteration, and only a widespread failure raises."""

import pytest
import torch

from helom.rl.nonfinite import NonfiniteGuard


def _step(guard, obs, rewards, env_nonfinite=None):
    dones = torch.zeros(obs["policy"].shape[0], dtype=torch.bool)
    time_outs = torch.ones_like(dones)
    return guard.clean_step(obs, rewards, dones, time_outs, env_nonfinite)


def test_bad_rows_are_zeroed_ended_and_counted():
    g = NonfiniteGuard(40, torch.device("cpu"), stop_fraction=0.2)
    a = torch.ones(40, 3)
    a[5, 1] = float("inf")
    a_clean = g.clean_actions(a)
    assert a_clean[5].tolist() == [1.0, 0.0, 1.0] and torch.isfinite(a_clean).all()
    obs = {"policy": torch.ones(40, 4)}
    obs["policy"][7, 2] = float("nan")
    rew = torch.ones(40)
    rew[9] = float("-inf")
    env_reset = torch.zeros(40, dtype=torch.int32)
    env_reset[11] = 1  # reset by the env itself: counted, its (finite) values kept
    rew, dones, time_outs = _step(g, obs, rew, env_reset)
    assert torch.isfinite(obs["policy"]).all() and obs["policy"][7, 2] == 0  # in place
    assert float(rew[9]) == 0.0 and float(rew[11]) == 1.0
    assert dones.nonzero().flatten().tolist() == [7, 9]
    assert not time_outs[[7, 9]].any() and time_outs.sum() == 38
    values = [float(v) for v in g.counts()]
    assert g.check(values, "iteration 0") == 4  # worlds 5 (actions), 7, 9, 11: 10 % of 40, under 20 %
    assert set(g.flagged) == {"actions", "rewards", "obs['policy']"}


def test_widespread_failure_raises_naming_tensors_and_worlds():
    g = NonfiniteGuard(40, torch.device("cpu"), stop_fraction=0.05)
    obs = {"policy": torch.ones(40, 4)}
    obs["policy"][:3, 0] = float("nan")
    _step(g, obs, torch.ones(40))
    with pytest.raises(FloatingPointError, match=r"obs\['policy'\] in 3 of 40 worlds at it 2.*\[0, 1, 2\]"):
        g.check([float(v) for v in g.counts()], "it 2")
