"""helom.eval rows, world assignment and statistics, without a simulator (fast)."""

from __future__ import annotations

import numpy as np
import pytest

from helom.eval.rows import AXES, DRAW_INDEX, DRAWS, PAPER_ROWS, PER_AXIS_ROWS, RECORDED
from helom.eval.stats import DrawSamples, error_bins, summarize

DEFAULT = np.array([0.0, 0.0, 0.0, 0.504, 0.219, -0.21], np.float32)


def test_error_bins_match_numpy():
    rng = np.random.default_rng(0)
    cmd = rng.uniform(-0.2, 0.2, 500)
    err = 0.1 * cmd + rng.normal(0, 0.01, 500)
    bins = error_bins(cmd, err, (-0.2, 0.2), nbins=4)
    assert [b["samples"] for b in bins] == [
        int(((cmd >= lo) & (cmd < lo + 0.1)).sum()) for lo in (-0.2, -0.1, 0.0, 0.1)
    ]
    second = err[(cmd >= -0.1) & (cmd < 0.0)]
    assert np.isclose(bins[1]["mean"], second.mean())
    assert np.isclose(bins[1]["mean_abs"], np.abs(second).mean())
    assert np.isclose(bins[1]["p90"], np.percentile(second, 90))
    # the commanded value's end point falls into the last bin, not a bin of its own
    assert sum(b["samples"] for b in error_bins(np.array([0.2, -0.2]), np.zeros(2), (-0.2, 0.2))) == 2


def test_rows_cover_table2_and_every_axis_sign_and_range():
    assert [(r.metric, r.range) for r in PAPER_ROWS] == [
        ("Linear velocity", "[-0.2, 0.2] m/s"),
        ("Linear velocity", "[-0.4, 0.4] m/s"),
        ("Angular velocity", "[-0.50, 0.50] rad/s"),
        ("Angular velocity", "[-0.75, 0.75] rad/s"),
        ("Foot tracking", "x [0.475, 0.725] m"),
        ("Foot tracking", "y [-0.300, 0.300] m"),
        ("Foot tracking", "z [-0.075, 0.075] m"),
    ]
    assert [r.paper for r in PAPER_ROWS] == [0.035, 0.044, 0.105, 0.128, 0.022, 0.010, 0.008]
    assert PAPER_ROWS[0].cols == (0, 1) and DRAWS[DRAW_INDEX["pooled_0.2"]].cols == (0, 1)
    keys = [r.key for r in PAPER_ROWS + PER_AXIS_ROWS]
    assert len(set(keys)) == len(keys) == 25 and len(DRAWS) == len(DRAW_INDEX) == 17
    want = {
        (axis, sign, half)
        for axis, halves in (("vx", (0.2, 0.4)), ("vy", (0.2, 0.4)), ("wz", (0.5, 0.75)))
        for half in halves
        for sign in ("pos", "neg", "both")
    }
    got = set()
    for r in PER_AXIS_ROWS:
        half = max(abs(b) for b in r.bounds)
        got.add((r.axis, r.sign, half))
        col = RECORDED.index(r.axis)
        assert r.cols == (col,)
        lo, hi = {"pos": (0.0, half), "neg": (-half, 0.0), "both": (-half, half)}[r.sign]
        assert r.bounds == (lo, hi)
        draws = [DRAWS[DRAW_INDEX[k]] for k in r.draws]
        assert len(draws) == (2 if r.sign == "both" else 1)
        assert all(d.cols == (col,) for d in draws)  # only its own axis is drawn
        assert min(d.bounds[0] for d in draws) == lo and max(d.bounds[1] for d in draws) == hi
        assert r.paper == {0.2: 0.035, 0.4: 0.044, 0.5: 0.105, 0.75: 0.128}[half]
    assert got == want
    # the paper's yaw rows are the per-axis yaw both-signs rows
    per_axis = {r.key: r for r in PER_AXIS_ROWS}
    assert (
        PAPER_ROWS[2].draws == per_axis["wz_0.5"].draws and PAPER_ROWS[3].draws == per_axis["wz_0.75"].draws
    )
    assert [a.key for a in AXES] == ["vx", "vy", "wz", "foot_x", "foot_y", "foot_z"]


def test_draw_offsets_leave_every_other_column_at_zero():
    default = np.array([0, 0, 0, 0.504, 0.219, -0.21, 0.504, -0.219, -0.21])
    for d in DRAWS:
        low, high = d.offsets(default)
        other = [c for c in range(9) if c not in d.cols]
        assert np.all(low[other] == 0) and np.all(high[other] == 0), d.key
        for c in d.cols:
            shift = default[c] if d.mode == "absolute" else 0.0
            assert np.allclose([low[c] + shift, high[c] + shift], d.bounds), d.key


def _samples(key: str, errors: np.ndarray, falls: int = 0) -> DrawSamples:
    """Samples of draw `key` whose commanded values lie in the draw's range and whose measured
    values are command - errors (every column: the errors of columns not drawn are off-axis errors)."""
    d = DRAWS[DRAW_INDEX[key]]
    m = len(errors)
    cmd = np.tile(DEFAULT, (m, 1))
    for c in d.cols:
        value = np.linspace(*d.bounds, m)
        cmd[:, c] = value if d.mode == "absolute" else DEFAULT[c] + value
    return DrawSamples(cmd, cmd - errors, DEFAULT, units=1, falls=falls)


def test_summarize_pools_draws_and_columns_and_counts_falls():
    rng = np.random.default_rng(1)
    errs = {d.key: rng.normal(0, 0.05, (30 + i, len(RECORDED))) for i, d in enumerate(DRAWS)}
    falls = {d.key: i % 3 for i, d in enumerate(DRAWS)}
    res = summarize({k: _samples(k, e, falls[k]) for k, e in errs.items()})
    assert len(res["rows"]) == 7 and len(res["per_axis_rows"]) == 18
    assert res["falls"] == sum(falls.values())
    rows = {r["key"]: r for r in res["rows"] + res["per_axis_rows"]}
    lin = rows["lin_0.2"]  # v_x and v_y errors of the pooled draw
    e = errs["pooled_0.2"][:, :2]
    assert lin["samples"] == e.size and np.isclose(lin["mean_abs"], np.abs(e).mean())
    assert np.isclose(lin["min"], e.min()) and np.isclose(lin["max"], e.max())
    both = rows["vy_0.4"]  # the two sign draws pooled, v_y errors only
    e = np.concatenate([errs["vy_0.4_pos"][:, 1], errs["vy_0.4_neg"][:, 1]])
    assert both["samples"] == e.size and np.isclose(both["mean"], e.mean())
    assert both["falls"] == falls["vy_0.4_pos"] + falls["vy_0.4_neg"] and both["units"] == 2
    assert np.isclose(
        both["off_axis_mean_abs"]["vx"],
        np.abs(np.concatenate([errs["vy_0.4_pos"][:, 0], errs["vy_0.4_neg"][:, 0]])).mean(),
    )
    neg = rows["vy_0.4_neg"]
    assert neg["samples"] == len(errs["vy_0.4_neg"]) and neg["command_range"] == [-0.4, 0.0]
    assert all(-0.4 - 1e-9 <= b["command_lo"] and b["command_hi"] <= 1e-9 for b in neg["by_command"])
    assert neg["meets_paper"] == (neg["mean_abs"] <= 0.044)
    assert rows["yaw_0.75"]["mean_abs"] == rows["wz_0.75"]["mean_abs"]
    fx = rows["foot_x"]  # absolute range: bins over [0.475, 0.725]
    assert fx["mode"] == "absolute" and fx["by_command"][0]["command_lo"] == pytest.approx(0.475)
    for r in rows.values():
        assert sum(b["samples"] for b in r["by_command"]) == r["samples"]
    # per-axis bins: every single-axis draw of the axis, over its widest range, 8 bins
    vx = res["axes"]["vx"]
    assert vx["samples"] == sum(
        len(errs[k]) for k in ("vx_0.2_pos", "vx_0.2_neg", "vx_0.4_pos", "vx_0.4_neg")
    )
    assert sum(b["samples"] for b in vx["by_command"]) == vx["samples"] and len(vx["by_command"]) == 8
    assert vx["command_range"] == [-0.4, 0.4]


def test_a_row_without_samples_reports_none():
    res = summarize({d.key: DrawSamples.empty(DEFAULT, units=1, falls=2) for d in DRAWS})
    r = res["rows"][0]
    assert r["samples"] == 0 and r["mean_abs"] is None and r["meets_paper"] is False and r["falls"] == 2


def test_assign_worlds_gives_every_draw_a_balanced_share():
    from helom.eval.tracking import assign_worlds

    for ndraws, n in ((17, 1024), (17, 17), (17, 16), (17, 2), (3, 7), (17, 1)):
        passes = assign_worlds(ndraws, n)
        assert len(passes) == -(-ndraws // n)
        seen = np.concatenate([np.unique(p) for p in passes])
        assert sorted(seen.tolist()) == list(range(ndraws))  # every draw once, in one pass
        for p in passes:
            assert p.shape == (n,) and np.all(np.diff(p) >= 0)  # contiguous blocks
            counts = np.bincount(p)[np.unique(p)]
            assert counts.min() >= 1 and counts.max() - counts.min() <= 1


def test_deployed_sampler_matches_the_env_sampler_rule():
    from helom.eval import deployed
    from kernels.commands import CommandConfig

    cfg = CommandConfig()
    assert (deployed.MIN_FOOT_SEP_Y, deployed.MAX_TRIES) == (cfg.min_foot_sep_y, cfg.max_tries)
    default = np.array([0, 0, 0, 0.504, 0.219, -0.21, 0.504, -0.219, -0.21])
    rng = np.random.default_rng(0)
    d = DRAWS[DRAW_INDEX["vx_0.4_neg"]]
    low, high = d.offsets(default)
    for _ in range(50):
        c = deployed.sample_command(rng, default, low, high, (4, 7))
        assert -0.4 <= c[0] <= 0.0 and np.array_equal(c[1:], default[1:])
    d = DRAWS[DRAW_INDEX["foot_y"]]
    low, high = d.offsets(default)
    ys = np.array([deployed.sample_command(rng, default, low, high, (4, 7))[[4, 7]] for _ in range(2000)])
    assert np.all(ys[:, 1] < ys[:, 0] - cfg.min_foot_sep_y)  # the right foot stays clear
    assert ys[:, 0].min() < default[4] - 0.25 and ys[:, 0].max() > default[4] + 0.29
