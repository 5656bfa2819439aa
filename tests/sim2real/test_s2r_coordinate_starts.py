"""Per-joint grid starts of the torque limit (fit.coordinate_starts): the joint-shared grid index of
initial_configs cannot give every joint of a chain its own start, and a joint whose start does not
bind has no gradient to leave it.

Benchmark tuning seed 379 (a 3-joint chain, torque limits 11.1 / 10.7 / 1.51 Nm; a tuning seed, never
a held-out one): the round-1 screening fit (25 iterations, 2 kept starts) left the third joint at its
non-binding start 3.63 Nm with the shared grid alone; with the per-joint starts it reaches 1.54 Nm."""

import numpy as np
import pytest
from s2r_tuning_case import tuning_case

from helom.sim2real import fit as F
from helom.sim2real.effects import LIBRARY
from helom.sim2real.workflow import Options, engine_for


@pytest.fixture(scope="module")
def case379(tmp_path_factory):
    engine, sel, truth = tuning_case(379, tmp_path_factory)
    return engine, sel, {j: e["torque_limit"]["tau_max"] for j, e in truth.items()}


def test_coordinate_starts_move_one_joint_at_a_time(case379):
    engine, sel, _ = case379
    data, scales = engine.data, sel.scales
    base = F.initial_configs(("torque_limit",), {}, data, scales)[0]
    variants = F.coordinate_starts(("torque_limit",), base, data, scales)
    grid = {
        j: LIBRARY["torque_limit"].params[0].grid(s) for j, s in zip(data.joint_names, scales, strict=True)
    }
    assert len(variants) == sum(len(g) for g in grid.values())
    for (jn, e, pn), cfg in variants:
        assert (e, pn) == ("torque_limit", "tau_max")
        changed = [j for j in cfg if cfg[j] != base[j]]
        assert changed in ([], [jn])
        assert np.isclose(cfg[jn][e][pn], grid[jn], rtol=1e-12).any()
    # effects without a per-joint parameter get none (their joint-shared grid is kept as it was)
    assert (
        F.coordinate_starts(
            ("delay",), {j: {"delay": {"delay": 0.01}} for j in data.joint_names}, data, scales
        )
        == []
    )


def test_per_joint_best_combines_only_improvements():
    base = {"a": {"torque_limit": {"tau_max": 5.0}}, "b": {"torque_limit": {"tau_max": 5.0}}}
    key = lambda j: (j, "torque_limit", "tau_max")  # noqa: E731

    def var(j, v):
        c = F.copy_config(base)
        c[j]["torque_limit"]["tau_max"] = v
        return key(j), c

    variants = [var("a", 1.0), var("a", 2.0), var("b", 1.0), var("b", 9.0)]
    out = F._per_joint_best(base, -1.0, variants, np.array([-1.5, -2.0, -0.5, np.nan]))
    assert out == {"a": {"torque_limit": {"tau_max": 2.0}}, "b": {"torque_limit": {"tau_max": 5.0}}}
    assert F._per_joint_best(base, -3.0, variants, np.array([-1.5, -2.0, -0.5, -1.0])) is None


def test_screening_fit_finds_each_joints_limit(case379):
    """The round-1 screening fit of the torque limit, as the selection runs it, reaches the limits of
    the two joints where they bind (the first joint's 11.1 Nm does not bind: any value above what it
    needs fits)."""
    engine, sel, truth = case379
    o = Options()
    res = F.fit(sel.pf, [(("torque_limit",), {})], sel.scales, iters=o.screen_iters, lr=o.lr, keep=2)[0]
    fitted = {j: res.config[j]["torque_limit"]["tau_max"] for j in truth}
    assert fitted["j2"] == pytest.approx(truth["j2"], rel=0.1)
    assert fitted["j1"] == pytest.approx(truth["j1"], rel=0.1)


def test_state_step_scale_reaches_every_problem_of_the_engine(case379):
    """Options.state_step_scale (the segments' initial-velocity Adam step) travels engine_for ->
    Problem: the step of every problem the selection builds is scaled, nothing else is."""
    engine, sel, _ = case379
    recs = [r.rec for r in engine.data.recs]
    scaled = engine_for(recs, 0.25)
    seg = sel.fit_s[:4]
    a, b = engine.problem(seg, 0.05), scaled.problem(seg, 0.05)
    np.testing.assert_allclose(b.state_step(), 0.25 * a.state_step(), rtol=1e-12)
    assert a.state_step()[0] > 0
    np.testing.assert_array_equal(b.state_bound(), a.state_bound())
