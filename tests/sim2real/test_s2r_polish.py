"""Polishing a fit by block-coordinate descent (fit.polish_fits): the segments' offsets at fixed
parameters, then the parameters at fixed offsets.

Benchmark tuning seed 868 (a 2-joint chain with backlash on both joints; a tuning seed, never a
held-out one): the workflow's joint Adam fit (2026-12-25, default options) named backlash and left it
at widths +5.9 / -9.1 % and rotor inertias -12.2 / +2.4 % of the truth, while the truth, its offsets
refitted, scores better on the same fit segments. Two polish rounds from that fit bring every
parameter within 5 %."""

import numpy as np
import pytest
from s2r_tuning_case import tuning_case

from helom.sim2real import fit as F

FITTED_868 = {
    "j0": {"backlash": {"width": 0.04516532855099718, "rotor_inertia": 0.0047491001588528346}},
    "j1": {"backlash": {"width": 0.04293620470701651, "rotor_inertia": 0.0006224961361389487}},
}
"""The workflow's fit of seed 868 before polishing (its report.json of 2026-12-25)."""


@pytest.fixture(scope="module")
def case868(tmp_path_factory):
    return tuning_case(868, tmp_path_factory)


def rel_errors(cfg, truth):
    return {
        (j, p): cfg[j]["backlash"][p] / truth[j]["backlash"][p] - 1
        for j in truth
        for p in ("width", "rotor_inertia")
    }


def test_the_case_is_the_one_measured(case868):
    _, _, truth = case868
    assert set(truth) == {"j0", "j1"} and all(set(e) == {"backlash"} for e in truth.values())
    # the fit being polished is off by more than the benchmark's 10 % somewhere
    assert max(abs(v) for v in rel_errors(FITTED_868, truth).values()) > 0.1


def test_polish_brings_the_fit_to_the_truth(case868):
    engine, sel, truth = case868
    P = sel.pf
    obj = lambda cfg: float(P.objective(engine.refine(P, [cfg])[0])[0])  # noqa: E731
    start = F.FitResult(("backlash",), F.copy_config(FITTED_868), np.inf, 4)
    out = F.polish_fits(P, [start], sel.scales, rounds=2)[0]
    assert out.effects == ("backlash",) and set(out.config) == {"j0", "j1"}
    err = rel_errors(out.config, truth)
    assert max(abs(v) for v in err.values()) < 0.05, err
    # a better optimum of the same objective: lower than the fit it started from, near the truth's
    # (at POLISH_LR 0.01 two rounds end 0.07 above it with every parameter within 3 %; at 0.03 they
    # reached it, parameters within 3.6 %, but ended farther from the truth on the tuning cases)
    assert obj(out.config) < obj(FITTED_868) - 0.1
    assert obj(out.config) <= obj(truth) + 0.1


def test_polish_keeps_a_fit_it_cannot_improve(case868):
    engine, sel, truth = case868
    P = sel.pf
    start = F.FitResult(("backlash",), F.copy_config(FITTED_868), -np.inf, 4)
    out = F.polish_fits(P, [start], sel.scales, rounds=1)[0]
    assert out.config == FITTED_868 and out.fit_objective == -np.inf


def test_selector_polish_keeps_names_and_reports(case868):
    _, sel, truth = case868
    r = sel.polish(("backlash",), F.copy_config(FITTED_868))
    assert r["kept"] and r["fit_after"] < r["fit_before"]
    assert set(r["config"]) == {"j0", "j1"} and all(set(e) == {"backlash"} for e in r["config"].values())
    assert np.isfinite(r["long_after"]) and r["long_after"] <= r["long_before"]
