"""Torque limits the training data cannot decide (helom/sim2real/limits.py): reported as a lower
bound, and scored by the benchmark as such beside the unchanged parameter target."""

import numpy as np

from helom.sim2real.benchmark import Case
from helom.sim2real.benchmark_score import score, summary_md, targets
from helom.sim2real.limits import BINDS, unbound_limits, unbound_note

T = np.linspace(0, 1, 50)


def _sims(peaks_per_rec, start_spike=0.0):
    """replay_signals-like dicts whose drive torque peaks at the given values (columns: joints), with
    `start_spike` Nm on every joint at the first sample (a replay's answer to its estimated start)."""
    wave = np.sin(6 * T)[:, None] / np.max(np.abs(np.sin(6 * T)))
    out = [{"tau": wave * np.array(p)} for p in peaks_per_rec]
    for s in out:
        s["tau"][0] = start_spike
    return out


def _unbound(cfg, joints, sims):
    return unbound_limits(cfg, joints, sims, [T] * len(sims), burn_in=0.05)


def test_a_limit_the_servo_never_reaches_is_a_lower_bound_at_the_largest_torque():
    cfg = {
        "j0": {"torque_limit": {"tau_max": 65.0}},  # never reached: 9.0 Nm at most
        "j1": {"torque_limit": {"tau_max": 1.25}},  # reached (saturated) in the second recording
        "j2": {"viscous_damping": {"damping": 0.1}},  # no limit: nothing to say
    }
    sims = _sims([(9.0, 1.0, 3.0), (8.0, 1.25, 2.0)], start_spike=33.0)  # the spike is left out
    out = _unbound(cfg, ["j0", "j1", "j2"], sims)
    assert list(out) == ["j0"]
    assert out["j0"]["tau_max_fitted"] == 65.0 and abs(out["j0"]["largest_torque"] - 9.0) < 1e-9
    # just below the binding share is unbound, at it binds
    edge = {"j0": {"torque_limit": {"tau_max": 10.0}}}
    assert _unbound(edge, ["j0"], _sims([(10.0 * BINDS - 1e-3,)]))
    assert not _unbound(edge, ["j0"], _sims([(10.0 * BINDS,)]))
    assert not _unbound(cfg, ["j0", "j1", "j2"], [])
    # without a burn-in the start spike would read as the largest torque
    spiked = unbound_limits(cfg, ["j0", "j1", "j2"], sims, [T, T], burn_in=0.0)
    assert spiked["j0"]["largest_torque"] == 33.0
    note = unbound_note("j0", out["j0"])
    assert "j0" in note and "tau_max >= 9 Nm" in note and "65 Nm" in note


def test_the_benchmark_scores_a_bound_beside_the_value():
    truth = {"j0": {"torque_limit": {"tau_max": 11.1}}, "j1": {"torque_limit": {"tau_max": 1.2}}}
    case = Case(379, "chain2", truth, ["torque_limit"], 0.005, 1e-4, 0, False, [1.0], [2.0], [], [], 10.0)
    rep = {
        "effects": [{"name": "torque_limit", "params": {"tau_max": {"j0": 65.0, "j1": 1.21}}}],
        "heldout_gap": {"gap_before": 0.1, "gap_after": 0.01, "score": "whole_recording"},
        "noise_floor": 1e-4,
        "unbound_limits": {"j0": {"tau_max_fitted": 65.0, "largest_torque": 9.0}},
    }
    res = score(case, rep)
    by = {p["joint"]: p for p in res["params"]}
    assert by["j0"]["rel_error"] > 4 and by["j0"]["lower_bound"] == 9.0 and by["j0"]["bound_holds"]
    assert "lower_bound" not in by["j1"]
    tg = targets([res])
    # the target is unchanged (a miss stays a miss); the bound is counted beside it
    assert tg["params_within_10pct"] == 1 and tg["params"] == 2 and tg["params_missed_bound_holds"] == 1
    assert "Of the misses, 1 are torque limits that never bind" in summary_md([res], "t", "n")
    older = dict(
        res,
        params=[
            {k: v for k, v in p.items() if k not in ("lower_bound", "bound_holds")} for p in res["params"]
        ],
    )
    assert "Of the misses" not in summary_md([older], "t", "n")  # scored before limits.py: no bounds
    # a bound the truth does not meet is not counted
    rep["unbound_limits"]["j0"]["largest_torque"] = 13.0
    assert targets([score(case, rep)])["params_missed_bound_holds"] == 0
