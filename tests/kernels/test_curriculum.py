"""kernels/curriculum.py: level ranges, EMA update vs numpy, independent dimensions, groups, seeding."""

import dataclasses

import numpy as np
import pytest
import warp as wp

from kernels.curriculum import PLANNER_TARGET_HI, PLANNER_TARGET_LO, Curriculum, CurriculumConfig

NWORLD = 8


def imask(m):
    return wp.array(np.asarray(m, np.int32), dtype=int)


def fsucc(s):
    return wp.array(np.asarray(s, np.float32), dtype=float)


def test_sampling_follows_level():
    cfg = CurriculumConfig()
    cur = Curriculum(NWORLD, cfg, range_lo=PLANNER_TARGET_LO, range_hi=PLANNER_TARGET_HI)
    lo, hi = np.array(PLANNER_TARGET_LO), np.array(PLANNER_TARGET_HI)
    for level in range(cfg.nlevel):
        cur.level.assign(np.full((1, 2), level, np.int32))
        t = []
        for _ in range(15):
            cur.sample(imask(np.ones(NWORLD)))
            t.append(cur.target.numpy().copy())
            np.testing.assert_array_equal(cur.target_level.numpy(), level)
        t = np.concatenate(t)
        f = (level + 1) / cfg.nlevel  # cumulative range around the center 0
        assert np.all(np.abs(t) <= f * hi + 1e-5)
        assert np.all(t.min(0) < f * lo * 0.6) and np.all(t.max(0) > f * hi * 0.6)


def test_ema_levels_move_independently():
    cfg = dataclasses.replace(CurriculumConfig(), ema_alpha=0.1, up_threshold=0.8, down_threshold=0.3)
    cur = Curriculum(NWORLD, cfg, range_lo=[0.0, -1.0], range_hi=[6.0, 1.0], center=[0.0, 0.0])
    cur.sample(imask(np.ones(NWORLD)))
    cur.level.assign(np.array([[0, 2]], np.int32))
    cur.sample(imask(np.ones(NWORLD)))

    ema = np.full(2, 0.55)
    level = np.array([0, 2])
    done = np.array([1, 1, 0, 1, 0, 0, 1, 0])
    success = np.stack([np.ones(NWORLD), np.zeros(NWORLD)], 1)  # dim 0 succeeds, dim 1 fails
    cur.update(imask(done), fsucc(success))
    n = done.sum()
    ema = ema + (1 - (1 - cfg.ema_alpha) ** n) * (success[done == 1].mean(0) - ema)
    np.testing.assert_allclose(cur.ema.numpy()[0], ema, rtol=1e-5)
    np.testing.assert_array_equal(cur.level.numpy()[0], level)  # 0.55 -> 0.71 / 0.36: no change yet

    cur.update(imask(done), fsucc(success))
    np.testing.assert_array_equal(cur.level.numpy()[0], [1, 1])  # up for y, down for yaw, independently
    np.testing.assert_allclose(cur.ema.numpy()[0], [0.55, 0.55])  # restarted at the midpoint
    np.testing.assert_array_equal(cur.count.numpy(), 0.0)

    # targets drawn at the old levels no longer count; only resampled worlds do
    cur.update(imask(np.ones(NWORLD)), fsucc(success))
    np.testing.assert_allclose(cur.ema.numpy()[0], [0.55, 0.55])
    cur.sample(imask([1, 0, 0, 0, 0, 0, 0, 0]))
    np.testing.assert_array_equal(cur.target_level.numpy()[0], [1, 1])
    cur.update(imask(np.ones(NWORLD)), fsucc(success))
    a = cfg.ema_alpha
    np.testing.assert_allclose(cur.ema.numpy()[0], [0.55 + a * 0.45, 0.55 - a * 0.55], rtol=1e-5)


def test_levels_saturate():
    cfg = dataclasses.replace(CurriculumConfig(), nlevel=2, ema_alpha=1.0)
    cur = Curriculum(NWORLD, cfg, range_lo=[-1.0], range_hi=[1.0])
    all_on = imask(np.ones(NWORLD))
    for _ in range(5):
        cur.sample(all_on)
        cur.update(all_on, fsucc(np.ones((NWORLD, 1))))
    assert cur.level.numpy()[0, 0] == 1
    for _ in range(5):
        cur.sample(all_on)
        cur.update(all_on, fsucc(np.zeros((NWORLD, 1))))
    assert cur.level.numpy()[0, 0] == 0


def test_per_world_groups_and_seeding():
    cfg = dataclasses.replace(CurriculumConfig(), ema_alpha=1.0)
    cur = Curriculum(NWORLD, cfg, range_lo=[-3.0], range_hi=[3.0], ngroup=NWORLD)
    all_on = imask(np.ones(NWORLD))
    cur.sample(all_on)
    success = np.zeros((NWORLD, 1))
    success[::2] = 1.0
    cur.update(all_on, fsucc(success))
    np.testing.assert_array_equal(cur.level.numpy()[:, 0], [1, 0, 1, 0, 1, 0, 1, 0])

    again = Curriculum(NWORLD, cfg, range_lo=[-3.0], range_hi=[3.0], ngroup=NWORLD)
    again.sample(all_on)
    other = Curriculum(NWORLD, dataclasses.replace(cfg, seed=5), range_lo=[-3.0], range_hi=[3.0])
    other.sample(all_on)
    first = Curriculum(NWORLD, cfg, range_lo=[-3.0], range_hi=[3.0], ngroup=NWORLD)
    first.sample(all_on)
    np.testing.assert_array_equal(first.target.numpy(), again.target.numpy())
    assert not np.allclose(first.target.numpy(), other.target.numpy())


def test_a_level_waits_one_generation_after_a_change():
    # Fixed-length episodes end early only when they fail, so the first to finish after a change (or
    # after a resume) are failures: with the gate the level waits until one generation (NWORLD
    # episodes) has been counted, without it the first two failures demote it.
    def run(min_per_world):
        cfg = dataclasses.replace(CurriculumConfig(), ema_alpha=0.5, min_episodes_per_world=min_per_world)
        cur = Curriculum(NWORLD, cfg, range_lo=[-3.0], range_hi=[3.0])
        cur.level.assign(np.array([[2]], np.int32))
        cur.sample(imask(np.ones(NWORLD)))
        early = np.zeros(NWORLD)
        early[:2] = 1  # two early failures (tilts)
        cur.update(imask(early), fsucc(np.zeros((NWORLD, 1))))
        after_failures = int(cur.level.numpy()[0, 0])
        late = 1 - early  # the other six end at the time limit, all successes
        cur.update(imask(late), fsucc(np.ones((NWORLD, 1))))
        return after_failures, int(cur.level.numpy()[0, 0]), cur

    assert run(0.0)[:2] == (1, 1)  # demoted by the early failures; the successes count at level 1 no more
    held, moved, cur = run(1.0)
    assert (held, moved) == (2, 3)  # 2 of 8 counted: held; all 8 counted (EMA 0.99): promoted
    np.testing.assert_array_equal(cur.since.numpy(), 0.0)  # the next change waits a generation again
    cur.sample(imask(np.ones(NWORLD)))
    cur.update(imask(np.ones(NWORLD) - np.eye(NWORLD)[0]), fsucc(np.zeros((NWORLD, 1))))
    assert cur.level.numpy()[0, 0] == 3 and cur.since.numpy()[0, 0] == NWORLD - 1
    cur.update(imask(np.eye(NWORLD)[0]), fsucc(np.zeros((NWORLD, 1))))
    assert cur.level.numpy()[0, 0] == 2


def test_staggered_first_episodes_are_not_judged():
    from kernels.planner_outcome import judged_episodes

    done = wp.array([1, 1, 0, 1], dtype=int)
    start = wp.array([0, 37, 12, 0], dtype=int)  # world 1 began 37 steps into its 25 s: cut short
    judged = wp.zeros(4, dtype=int)
    wp.launch(judged_episodes, dim=4, inputs=[done, start], outputs=[judged])
    np.testing.assert_array_equal(judged.numpy(), [1, 0, 0, 1])


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="center"):
        Curriculum(NWORLD, CurriculumConfig(), range_lo=[0.0], range_hi=[1.0], center=[2.0])
    with pytest.raises(ValueError, match="config"):
        Curriculum(
            NWORLD,
            dataclasses.replace(CurriculumConfig(), down_threshold=0.9),
            range_lo=[0.0],
            range_hi=[1.0],
        )
    with pytest.raises(ValueError, match="config"):
        Curriculum(
            NWORLD,
            dataclasses.replace(CurriculumConfig(), min_episodes_per_world=-1.0),
            range_lo=[0.0],
            range_hi=[1.0],
        )
