"""kernels/commands.py: ranges, foot-separation constraint, masks, seeding, resample timer."""

import dataclasses

import numpy as np
import pytest
import warp as wp

from kernels.commands import P_LF_Y, P_RF_Y, CommandConfig, CommandSampler, command_default

NWORLD = 8
FOOT_DEFAULT = np.array([[0.35, 0.25, -0.2], [0.35, -0.25, -0.2]])  # left, right front foot (base frame)


def imask(m):
    return wp.array(np.asarray(m, np.int32), dtype=int)


def make(cfg=None, **kw):
    return CommandSampler(NWORLD, cfg or CommandConfig(), cmd_default=command_default(FOOT_DEFAULT), **kw)


def test_ranges_constraint_and_mask():
    cfg = CommandConfig()
    s = make(cfg)
    low, high = cfg.low_high()
    center = command_default(FOOT_DEFAULT)[0]
    samples = []
    mask = np.array([1, 0, 1, 1, 0, 1, 1, 1])
    for _ in range(30):
        before = s.command.numpy().copy()
        s.resample(imask(mask))
        c = s.command.numpy()
        np.testing.assert_array_equal(c[mask == 0], before[mask == 0])  # untouched worlds
        samples.append(c[mask == 1])
    c = np.concatenate(samples)
    off = c - center
    assert np.all(off >= low - 1e-6) and np.all(off <= high + 1e-6)
    assert np.all(c[:, P_RF_Y] < c[:, P_LF_Y] - cfg.min_foot_sep_y)
    # the draws cover the ranges (180 samples per entry)
    assert np.all(off.min(0) < low + 0.2 * (high - low)) and np.all(off.max(0) > high - 0.2 * (high - low))
    np.testing.assert_array_equal(s.command.numpy()[mask == 0], 0.0)
    np.testing.assert_array_equal(s.rng_counter.numpy(), 30 * mask)


def test_constraint_rejection_and_projection():
    # Default feet 0.1 m apart with +-0.2 m offsets: the constraint is often violated, and with
    # max_tries = 0 every violating draw goes through the projection.
    foot = np.array([[0.3, 0.05, -0.2], [0.3, -0.05, -0.2]])
    for tries in (16, 0):
        cfg = dataclasses.replace(CommandConfig(), max_tries=tries)
        s = CommandSampler(NWORLD, cfg, cmd_default=command_default(foot))
        for _ in range(20):
            s.resample(imask(np.ones(NWORLD)))
            c = s.command.numpy()
            assert np.all(c[:, P_RF_Y] < c[:, P_LF_Y] - cfg.min_foot_sep_y)
            assert np.all(np.abs(c[:, P_LF_Y] - foot[0, 1]) <= 0.2 + cfg.min_foot_sep_y / 2 + 0.002)


def test_seeding_is_reproducible_and_per_world():
    a, b, other = make(), make(), make(dataclasses.replace(CommandConfig(), seed=7))
    all_on = imask(np.ones(NWORLD))
    a.resample(all_on)
    b.resample(imask([1, 1, 0, 0, 0, 0, 0, 0]))
    b.resample(imask([0, 0, 1, 1, 1, 1, 1, 1]))
    other.resample(all_on)
    # each world's k-th draw depends only on (seed, world, k), not on which others were resampled
    np.testing.assert_array_equal(a.command.numpy(), b.command.numpy())
    assert not np.allclose(a.command.numpy(), other.command.numpy())
    first = a.command.numpy().copy()
    a.resample(all_on)
    assert not np.allclose(first, a.command.numpy())
    assert len({tuple(row) for row in first.round(6)}) == NWORLD  # worlds differ


def test_custom_ranges_per_world_and_no_constraint():
    ncmd = 3
    low = np.zeros((NWORLD, ncmd), np.float32)
    high = np.zeros((NWORLD, ncmd), np.float32)
    high[:, 0] = np.arange(NWORLD) * 0.1  # world w: vx in [0, 0.1 w]
    s = CommandSampler(
        NWORLD, CommandConfig(), cmd_default=np.zeros(ncmd), cmd_low=low, cmd_high=high, sep_cols=None
    )
    for _ in range(5):
        s.resample(imask(np.ones(NWORLD)))
        c = s.command.numpy()
        assert np.all(c[:, 0] <= high[:, 0] + 1e-6) and np.all(c[:, 1:] == 0.0)
    s.set_ranges(low, high * 0.0)
    s.resample(imask(np.ones(NWORLD)))
    np.testing.assert_array_equal(s.command.numpy(), 0.0)
    with pytest.raises(ValueError, match="cmd_low"):
        s.set_ranges(high, low - 1.0)


def test_resample_timer():
    cfg = dataclasses.replace(CommandConfig(), resample_steps=3)
    s = make(cfg)
    masks = []
    for step in range(7):
        reset = np.zeros(NWORLD, np.int32)
        if step == 1:
            reset[0] = 1
        s.step(imask(reset))
        masks.append(s.mask.numpy().copy())
    masks = np.array(masks)
    np.testing.assert_array_equal(masks[:, 1], [0, 0, 1, 0, 0, 1, 0])  # every 3rd step
    np.testing.assert_array_equal(masks[:, 0], [0, 1, 0, 0, 1, 0, 0])  # reset restarts the period
    np.testing.assert_array_equal(s.rng_counter.numpy(), masks.sum(0))

    never = make(dataclasses.replace(CommandConfig(), resample_steps=0))
    for _ in range(4):
        never.step(imask(np.zeros(NWORLD)))
    np.testing.assert_array_equal(never.rng_counter.numpy(), 0)


def test_single_axis_and_stand_draws():
    # stand_prob 0.2, single_axis_prob 0.5: about 20 % of draws have all three velocities zero,
    # about 50 % exactly one non-zero (each axis about a third of those), the rest all three.
    cfg = dataclasses.replace(CommandConfig(), stand_prob=0.2, single_axis_prob=0.5, seed=3)
    s = make(cfg)
    vel = []
    for _ in range(400):
        s.resample(imask(np.ones(NWORLD)))
        vel.append(s.command.numpy()[:, :3].copy())
    vel = np.concatenate(vel)
    nonzero = (vel != 0.0).sum(1)
    frac = np.bincount(nonzero, minlength=4) / len(vel)
    assert abs(frac[0] - 0.2) < 0.04 and abs(frac[1] - 0.5) < 0.04 and abs(frac[3] - 0.3) < 0.04
    assert frac[2] == 0.0
    single = vel[nonzero == 1]
    per_axis = (single != 0.0).sum(0) / len(single)
    assert np.all(np.abs(per_axis - 1 / 3) < 0.06)
    # the foot entries are still drawn on every draw and keep the separation constraint
    c = s.command.numpy()
    assert np.all(c[:, P_RF_Y] < c[:, P_LF_Y] - cfg.min_foot_sep_y)


def test_single_axis_off_keeps_the_old_stream_and_bad_probs_rejected():
    a, b = make(CommandConfig(seed=5)), make(dataclasses.replace(CommandConfig(seed=5), n_vel=0))
    for s in (a, b):
        s.resample(imask(np.ones(NWORLD)))
    np.testing.assert_array_equal(a.command.numpy(), b.command.numpy())
    with pytest.raises(ValueError, match="stand_prob"):
        make(dataclasses.replace(CommandConfig(), stand_prob=0.7, single_axis_prob=0.5))
    with pytest.raises(ValueError, match="n_vel"):
        make(dataclasses.replace(CommandConfig(), n_vel=10))
