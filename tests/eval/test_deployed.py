"""helom.eval.deployed: the tracking rows through helom.deploy in plain MuJoCo, on a few short episodes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from helom import REPO_ROOT
from helom.eval.deployed import episode_samples, run_mujoco
from helom.eval.rows import DRAW_INDEX, DRAWS

POLICY = REPO_ROOT / "assets/checkpoints/controller/policy.pt"
KEYS = ("vx_0.2_pos", "vy_0.4_neg", "wz_0.75_neg", "foot_x", "foot_z")
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")


@pytest.fixture(scope="module")
def samples():
    import torch

    torch.set_num_threads(1)
    draws = [DRAWS[DRAW_INDEX[k]] for k in KEYS]
    return run_mujoco(POLICY, draws, episodes=2, seconds=0.4, hold=0.2, settle=0.06, seed=5)


def test_deployed_draws_command_only_their_columns(samples):
    for key in KEYS:
        d, s = DRAWS[DRAW_INDEX[key]], samples[key]
        assert s.units == 2 and s.falls == 0, key
        assert s.command.shape == (2 * 2 * 7, 6), key  # 2 episodes x 2 holds x (10 - 3 settle) steps
        other = [c for c in range(6) if c not in d.cols]
        assert np.array_equal(s.command[:, other], np.tile(s.default[other], (len(s.command), 1))), key
        c = d.cols[0]
        shown = s.command[:, c] - (0.0 if d.mode == "absolute" else s.default[c])
        assert np.all((shown >= d.bounds[0] - 1e-6) & (shown <= d.bounds[1] + 1e-6)), key
        # one command per hold, a new one for the next hold, new draws for the second episode
        holds = s.command[:, c].reshape(4, 7)
        assert np.all(holds == holds[:, :1]) and len(np.unique(holds[:, 0])) == 4, key


def test_deployed_measures_in_the_base_frame(samples):
    s = samples["vx_0.2_pos"]
    assert np.abs(s.measured[:, 3:] - s.default[3:]).max() < 0.03  # the foot at home, base frame
    fz = samples["foot_z"]  # the foot follows its z command
    assert np.corrcoef(fz.command[:, 5], fz.measured[:, 5])[0, 1] > 0.5


def test_deployed_and_sim_share_the_default_command():
    """Both back ends show offsets against the same default (the sidecar's and the env's)."""
    import warp as wp

    from helom.deploy.sidecar import read_sidecar
    from helom.eval.tracking import make_env

    wp.config.quiet = True
    env, _ = make_env(1, "cpu", 0, 0.1, False)
    side = read_sidecar(POLICY.with_suffix(".json"))
    assert np.allclose(env.commands.cmd_default.numpy()[0], side.command_default, atol=1e-6)


def test_deployed_falls_are_counted():
    """A fall threshold above the robot: every episode falls at its first state, no sample counts."""
    draws = [DRAWS[DRAW_INDEX["vx_0.2_pos"]]]
    s = run_mujoco(POLICY, draws, episodes=3, seconds=0.2, hold=0.1, settle=0.02, seed=0, min_base_height=1.0)
    assert s["vx_0.2_pos"].falls == 3 and s["vx_0.2_pos"].command.shape == (0, 6)


def test_episode_samples_gating_and_frames():
    """hold 5 steps, settle 2: samples of steps whose command was held 2..4 steps, none from the fall on;
    the foot in the frame of a base turned 90 degrees about z."""
    t, ncmd = 12, 9
    q = np.tile([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)], (t + 1, 1))  # yaw +90 deg
    base = np.tile([1.0, 2.0, 0.3], (t + 1, 1))
    feet = np.zeros((t + 1, 6, 3))
    feet[:, 0] = base + [0.0, 0.5, -0.2]  # world: +y of the base, i.e. base-frame +x
    log = SimpleNamespace(
        commands=np.arange(t * ncmd, dtype=float).reshape(t, ncmd),
        base_quat=q,
        base_pos=base,
        feet_pos=feet,
        base_lin_vel=np.arange((t + 1) * 3, dtype=float).reshape(t + 1, 3),
        base_ang_vel=np.zeros((t + 1, 3)),
        fell=True,
        fall_step=9,
    )
    cmd, meas = episode_samples(log, hold_steps=5, settle_steps=2)
    kept = [1, 2, 3, 6, 7]  # held = k % 5 + 1 in [2, 4], state k + 1 before the fall (state 9)
    assert np.array_equal(cmd, log.commands[kept, :6].astype(np.float32))
    assert np.allclose(meas[:, :2], log.base_lin_vel[[k + 1 for k in kept], :2])
    assert np.allclose(meas[:, 3:], [0.5, 0.0, -0.2], atol=1e-6)
    log.fell, log.fall_step = False, -1
    cmd, _ = episode_samples(log, hold_steps=5, settle_steps=2)
    assert np.array_equal(cmd, log.commands[[1, 2, 3, 6, 7, 8, 11], :6].astype(np.float32))
