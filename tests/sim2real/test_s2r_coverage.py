"""A held-out regime the training data lack (regimes.py): the servo_off row of the regime tables and
the report note. On sts3250_lift_and_drop (docs/sim2real/bam/sts3250_diagnosis.md section 6) the
training data are all servo-on and 73 % of the held-out samples are a torque-off free swing; the
selection cannot check what its effects do there, and that is where the held-out residual is."""

from types import SimpleNamespace

import numpy as np

from helom.sim2real.regimes import REGIMES, SERVO_OFF, coverage_notes, regime_masks, regime_table


def _pendulum(n: int = 400, off_from: int | None = 100):
    t = np.arange(n) * 0.01
    q_cmd = np.sin(2 * np.pi * t)[:, None]
    q = 0.9 * q_cmd
    on = None if off_from is None else (np.arange(n) < off_from).astype(float)[:, None]
    return t, q, q_cmd, on


def test_servo_off_regime_row():
    t, q, q_cmd, on = _pendulum()
    load = np.abs(q_cmd - q)
    # without the flag the masks are the five motion regimes, as before
    assert set(regime_masks(t, q, q_cmd, None, load, on)) == set(REGIMES)
    masks = regime_masks(t, q, q_cmd, None, load, on, with_servo_off=True)
    assert masks[SERVO_OFF][:, 0].tolist() == (on[:, 0] == 0).tolist()
    # a residual that lives in the free swing: the servo_off row carries it, its share is 0.75
    res = np.where(on == 0, 0.5, 0.01)
    tab = regime_table({"nominal": np.zeros_like(res), "updated": res}, masks)
    assert tab[SERVO_OFF]["share"] == 0.75
    assert abs(tab[SERVO_OFF]["updated"] - 0.5) < 1e-12 and tab[SERVO_OFF]["updated"] > tab["all"]["updated"]
    # logged but never off (the training data of sts3250_lift_and_drop): a row of share 0, no RMSE
    t, q, q_cmd, on_all = _pendulum(off_from=10_000)
    m = regime_masks(t, q, q_cmd, None, load, on_all, with_servo_off=True)
    row = regime_table({"nominal": res}, m)[SERVO_OFF]
    assert row["share"] == 0.0 and row["nominal"] is None
    # no servo_on signal anywhere: no row
    assert SERVO_OFF not in regime_table({"nominal": res}, regime_masks(t, q, q_cmd, None, load))


def _rec(off_from: int, amp: float = 1.0):
    t, q, _, on = _pendulum(off_from=off_from)
    return SimpleNamespace(t=t, q=amp * q, qd=None, servo_on=on, joint_names=["pendulum"])


def test_coverage_notes_servo_off_and_speed():
    train = [_rec(10_000), _rec(10_000)]  # servo on throughout (logged)
    # a torque-off tail (75 %): the servo-off note, not the speed one (same motion)
    (note,) = coverage_notes(train, [_rec(100)])
    assert "75 % of the held-out samples" in note and "0.0 % of the training" in note
    # covered: the same data on both sides, or servo-off samples in training too
    assert coverage_notes(train, train) == []
    assert coverage_notes([_rec(100)], [_rec(100)]) == []
    # no servo_on signal at all (the synthetic benchmark): no note
    bare = [SimpleNamespace(t=_pendulum()[0], q=_pendulum()[1], qd=None, servo_on=None)]
    assert coverage_notes(bare, bare) == []
    # faster held-out motion (2x the amplitude at the same frequency): the speed note
    (note,) = coverage_notes(train, [_rec(10_000, amp=2.0)])
    assert note.startswith("joint pendulum: the held-out speeds reach") and "fastest training" in note
    # slower held-out motion: none
    assert coverage_notes(train, [_rec(10_000, amp=0.5)]) == []
