"""The windowed (multiple-shooting) held-out score of the workflow's show step: windows of
`Options.window` s, each replayed from the measured state at its start, pooled; a paired test of
nominal vs updated over the windows."""

from types import SimpleNamespace

import numpy as np
import pytest
from s2r_generator import make_case
from s2r_walk import make_walk_log

from helom.sim2real.recording import load_recording
from helom.sim2real.show import MIN_WINDOW_SAMPLES, HeldOut, Models, replay_windows, windowed_score, windows
from helom.sim2real.workflow import OptionError, Options, run_workflow

KP_SCALE = 0.6  # hidden effect of the walking log: walking servos 40 % softer than nominal
ALPHA = 0.01
QUIET = dict(log=lambda *_: None)


def _part(n: int, dt: float = 0.02, i0: int = 0) -> HeldOut:
    return HeldOut(SimpleNamespace(t=dt * np.arange(i0 + n)), i0, i0 + n)


def _lengths(ws: list[HeldOut]) -> list[int]:
    return [w.i1 - w.i0 for w in ws]


def test_windows_tile_the_heldout_part():
    ws = windows(_part(500, i0=350), 0.5)  # 10 s at 50 Hz after a training part
    assert _lengths(ws) == [25] * 20 and ws[0].i0 == 350 and ws[-1].i1 == 850
    assert all(a.i1 == b.i0 for a, b in zip(ws[:-1], ws[1:], strict=True))
    # a tail under half a window (a log cut at a fall) joins the window before it
    assert _lengths(windows(_part(505), 0.5)) == [25] * 19 + [30]
    assert _lengths(windows(_part(515), 0.5)) == [25] * 20 + [15]  # 0.28 s: kept
    # a part shorter than one window is one window
    assert _lengths(windows(_part(15), 0.5)) == [15]
    assert _lengths(windows(_part(3), 0.5)) == [3]


@pytest.fixture(scope="module")
def soft_walk(tmp_path_factory):
    whole, _, _ = make_walk_log(
        tmp_path_factory.mktemp("walk"), seconds=3.0, with_tau=True, kp_scale=KP_SCALE
    )
    return load_recording(whole)


def test_windowed_score_separates_truth_from_nominal(soft_walk):
    """The scoring alone, given the truth model as the "updated" one (the workflow never sees it: its own
    naming of this effect is tested in test_s2r_whole_robot_fit.py)."""
    rec = soft_walk
    models = Models(rec.joint_names)
    truth = {j: {"gain_scale": {"kp_scale": KP_SCALE}} for j in rec.joint_names}
    wins = [windows(HeldOut(rec, 45, len(rec.t)), 0.5)]  # the last 70 %, 2.1 s
    res_nom, res_truth = replay_windows(models, wins, None), replay_windows(models, wins, truth)
    # every window starts from the measured state (whole robot: base and front legs too)
    assert all(np.abs(r[0]).max() < 1e-12 for r in res_nom + res_truth)
    score = windowed_score(wins, res_nom, res_truth, eps2=1e-8, alpha=ALPHA)
    msg = (
        f"{score['windows']} windows: nominal {score['gap_before']:.4g} rad, "
        f"truth {score['gap_after']:.4g} rad, p {score['p_value']:.2g}"
    )
    print(msg)
    assert score["windows"] == 4, msg
    assert score["gap_after"] < 0.05 * score["gap_before"], msg
    assert score["p_value"] <= ALPHA and score["significant"], msg
    per = score["per_window"]
    assert all(p["updated_rmse"] < p["nominal_rmse"] for p in per), per
    n = np.array([b - a for a, b in (p["samples"] for p in per)])
    pooled = np.sqrt(np.sum(n * np.array([p["nominal_rmse"] for p in per]) ** 2) / n.sum())
    assert pooled == pytest.approx(score["gap_before"], rel=1e-9)


@pytest.fixture(scope="module")
def bench_case(tmp_path_factory):
    return make_case(tmp_path_factory.mktemp("bench"), {"delay": {"delay": 0.03}}, seed=3)


def test_window_longer_than_heldout_reproduces_whole_score(bench_case, tmp_path):
    train, test = bench_case
    opts = Options(plots=False, iters=40, window=100.0, effects=("delay", "coulomb_friction", "gain_scale"))
    rep = run_workflow(train, tmp_path / "out", test, opts, **QUIET)
    assert [e["name"] for e in rep["effects"]] == ["delay"], rep["effects"]
    w = rep["windowed"]
    assert w["windows"] == len(test)
    assert w["gap_before"] == pytest.approx(rep["gap_before"], rel=1e-9, abs=1e-12)
    assert w["gap_after"] == pytest.approx(rep["gap_after"], rel=1e-9, abs=1e-12)
    assert w["gap_after"] < 0.5 * w["gap_before"], w
    # bench logs keep the whole-recording headline
    assert rep["heldout_gap"]["score"] == "whole_recording"
    assert rep["heldout_gap"]["gap_after"] == rep["gap_after"]


@pytest.mark.parametrize("bad", [0.0, -0.5, float("nan"), float("inf")])
def test_bad_window_raises_naming_it(bench_case, tmp_path, bad):
    train, test = bench_case
    with pytest.raises(OptionError, match=r"option window \(--window\)"):
        run_workflow(train, tmp_path / "out", test, Options(plots=False, window=bad), **QUIET)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(alpha=0.0), r"option alpha \(--alpha\) = 0.0: expected a significance level"),
        (dict(screen_alpha=1.5), r"option screen_alpha \(--screen-alpha\) = 1.5: expected"),
        (dict(alpha=0.05, screen_alpha=0.01), r"option screen_alpha .*below alpha 0.05"),
        (dict(segment=-0.25), r"option segment \(--segment\) = -0.25: expected a positive"),
        (dict(max_segments=0), r"option max_segments \(--max-segments\) = 0: expected a positive whole"),
        (dict(state_step_scale=0.0), r"option state_step_scale \(--state-step-scale\) = 0.0: expected a pos"),
        (dict(state_step_scale=float("nan")), r"option state_step_scale \(--state-step-scale\) = nan"),
        (dict(polish_rounds=-1), r"option polish_rounds \(--polish-rounds\) = -1: expected a whole"),
        (dict(polish_rounds=1.5), r"option polish_rounds \(--polish-rounds\) = 1.5: expected a whole"),
    ],
)
def test_bad_levels_and_segments_raise_naming_them(bench_case, tmp_path, kw, match):
    train, test = bench_case
    with pytest.raises(OptionError, match=match):
        run_workflow(train, tmp_path / "out", test, Options(plots=False, **kw), **QUIET)
    assert not (tmp_path / "out").exists()


def test_window_under_min_samples_raises(bench_case, tmp_path):
    train, test = bench_case
    short = (MIN_WINDOW_SAMPLES - 2) * 0.01  # 10 ms samples
    with pytest.raises(OptionError, match=r"option window .*shorter than 5 samples"):
        run_workflow(train, tmp_path / "out", test, Options(plots=False, window=short), **QUIET)
    assert not (tmp_path / "out").exists()


def test_cli_bad_window(bench_case, tmp_path, capsys):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
    from sim2real_gap import main

    train, test = bench_case
    rc = main([*map(str, train), "--test", *map(str, test), "--out", str(tmp_path / "out"), "--window", "0"])
    assert rc == 2
    assert "--window" in capsys.readouterr().err
