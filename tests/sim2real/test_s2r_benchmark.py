"""The benchmark generator (helom/sim2real/benchmark.py, plants.py) and its scoring: cases are drawn
from their seed; the generator's truth models (MuJoCo API, its own per-step friction) agree with the
workflow's written models of the same parameters; the summary counts every case."""

import json

import mujoco
import numpy as np
import pytest

from helom.sim2real.benchmark import EFFECTS, HELDOUT_SEEDS, Case, draw_case, simulate
from helom.sim2real.benchmark_score import confusion, outcome, score, summary_md, targets
from helom.sim2real.model_writer import updated_model
from helom.sim2real.plants import apply_truth, draw_plant
from helom.sim2real.recording import load_recording, save_recording
from helom.sim2real.replay import replay


def test_case_is_drawn_from_its_seed(tmp_path):
    a = draw_case(24, tmp_path / "a", duration=1.5)
    b = draw_case(24, tmp_path / "b", duration=1.5)
    assert a.effects == b.effects and a.family == b.family and a.noise == b.noise
    assert 24 not in HELDOUT_SEEDS
    assert len(a.train) == 4 and len(a.test) == 2
    recs = [load_recording(p) for p in a.train + a.test]
    assert {r.meta["gain"] for r in recs[:4]} == set(a.gains_train)
    assert recs[5].meta["gain"] not in a.gains_train  # an operating point the fit has not seen
    assert len({r.model_path for r in recs}) == 3
    truth = json.loads((tmp_path / "a" / "truth.json").read_text())
    assert truth["names"] == a.names and not any("truth" in str(r.model_path) for r in recs)
    np.testing.assert_array_equal(recs[0].q, load_recording(b.train[0]).q)


CROSS = {
    "coulomb+viscous": {"coulomb_friction": {"friction": 0.05}, "viscous_damping": {"damping": 0.02}},
    "delay+gain": {"delay": {"delay": 0.02}, "gain_scale": {"kp_scale": 0.6}},
    "stribeck+load": {
        "stribeck_friction": {"static": 0.05, "velocity": 0.4},
        "load_friction": {"coefficient": 0.1},
    },
    "series_elasticity": {"series_elasticity": {"stiffness": 20.0, "rotor_inertia": 0.002}},
    "torque_limit+armature": {"torque_limit": {"tau_max": 0.4}, "armature": {"armature": 0.003}},
}


@pytest.mark.parametrize("name", list(CROSS))
def test_truth_agrees_with_written_model(tmp_path, name):
    """Two implementations of each effect: the generator's (plants.apply_truth, benchmark.simulate) and
    the workflow's (model_writer + replay) give the same motion for the same parameters."""
    plant = draw_plant("chain2", np.random.default_rng(5))
    spec = plant.build(1.0)
    spec.compile()
    nominal = tmp_path / "nominal.xml"
    nominal.write_text(spec.to_xml())
    eff = {j: CROSS[name] for j in plant.joints}
    spec = plant.build(1.0)
    m0 = spec.compile()
    dyn = {}
    for j in plant.joints:
        apply_truth(spec, m0, j, eff[j], dyn)
    truth = spec.compile()
    dt = 0.01
    t = np.arange(0, 2.0, dt)
    qc = 0.5 * np.sin(2 * np.pi * np.array([[0.7, 1.3]]) * t[:, None]) + 0.2 * np.sign(np.sin(3 * t))[:, None]
    sim = simulate(truth, plant, qc, dt, dyn)
    rec = load_recording(
        save_recording(tmp_path / "r.npz", t, qc, sim["q"], plant.joints, nominal, dt, qd=sim["qd"])
    )
    # from 0.5 s on: the generator starts at rest with the rotor undeflected, the replay from the
    # measured state with a rotor at the deflection the measured motion needs
    q = replay(updated_model(nominal, plant.joints, eff), rec, 50)
    assert np.ptp(rec.q[50:]) > 0.3
    # measured: 7e-7 rad rigid (the nominal MJCF's 6 significant digits), 2e-3 rad with the rotor
    # (its initial deflection is estimated from the measured motion), 1e-4 rad with friction that
    # follows the servo torque (the replay's first step knows no earlier torque than its own)
    err = np.abs(q - rec.q[50:]).max()
    tol = {"series_elasticity": 5e-3, "stribeck+load": 5e-4}
    assert err < tol.get(name, 1e-5), err
    # and the effect matters: the nominal model is far off
    assert np.abs(replay(mujoco.MjModel.from_xml_path(str(nominal)), rec, 50) - rec.q[50:]).max() > 0.01


def test_summary_counts_every_case():
    base = dict(family="pendulum", gap_before=0.1, params=[], seconds=1.0)
    results = [
        dict(
            base,
            seed=1,
            truth=["delay"],
            named=["delay"],
            exact=True,
            gap_after=0.01,
            cut=0.9,
            params=[{"rel_error": 0.01}],
        ),
        dict(
            base,
            seed=2,
            truth=["delay", "backlash"],
            named=["delay", "armature"],
            exact=False,
            gap_after=0.05,
            cut=0.5,
        ),
        dict(base, seed=3, truth=[], named=[], exact=True, gap_after=0.1, cut=0.0),
    ]
    rows, cols, C = confusion(results)
    assert C[rows.index("delay"), cols.index("delay")] == 2
    assert C[rows.index("backlash"), cols.index("armature")] == 1  # the missed effect meets the wrong name
    assert C[rows.index("none (clean / extra)"), cols.index("nothing")] == 1
    assert C[rows.index("backlash"), cols.index("delay")] == 0  # a correct name stays on the diagonal
    assert C.sum() == 4 and set(EFFECTS) <= set(rows)
    # a pair named exactly adds only to the diagonal; a missed effect with no wrong name is 'nothing';
    # an extra name beyond the truth is in the last row
    more = [
        dict(base, seed=4, truth=["delay", "backlash"], named=["backlash", "delay"], exact=True, cut=0.9),
        dict(base, seed=5, truth=["armature"], named=[], exact=False, cut=0.0),
        dict(base, seed=6, truth=["delay"], named=["delay", "backlash"], exact=False, cut=0.9),
    ]
    rows, cols, C2 = confusion(more)
    assert np.trace(C2[: len(EFFECTS), : len(EFFECTS)]) == 3 and C2.sum() == 5
    assert C2[rows.index("armature"), cols.index("nothing")] == 1
    assert C2[rows.index("none (clean / extra)"), cols.index("backlash")] == 1
    tg = targets(results)
    assert (tg["exact"], tg["named_cases"], tg["cut_ok"], tg["clean_named_nothing"]) == (2, 2, 1, 1)
    md = summary_md(results, "t", "note")
    assert "| 2 | pendulum | delay, backlash | delay, armature | **no** |" in md and "**not met**" in md


def test_outcome_categories_beside_the_targets():
    """A short cut is 'truth cannot cut' when the truth's own cut is short too, 'sensitive' when only
    the whole-recording replay fails (windows from the measured state cut it); the old target still
    counts both as failures."""
    base = dict(
        family="chain2", gap_before=1.0, gap_after=0.5, params=[], seconds=1.0, truth=["torque_limit"]
    )
    ok = dict(base, seed=1, named=["torque_limit"], exact=True, cut=0.9, truth_cut=0.95, cut_windowed=0.2)
    sens = dict(ok, seed=2, cut=-0.2, cut_windowed=0.9)
    flat = dict(ok, seed=3, cut=0.1, truth_cut=0.08, cut_windowed=0.9)
    bad = dict(ok, seed=4, cut=0.1, cut_windowed=0.5)
    wrong = dict(ok, seed=5, named=["backlash"], exact=False)
    clean = dict(base, seed=6, truth=[], named=[], exact=True, cut=0.0)
    old = dict(sens, seed=7, cut_windowed=None)  # a result scored before windowed cuts were kept
    rs = [ok, sens, flat, bad, wrong, clean, old]
    assert [outcome(r) for r in rs] == [
        "cut",
        "sensitive",
        "truth cannot cut",
        "not cut",
        "misnamed",
        "clean",
        "not cut",
    ]
    tg = targets(rs)
    assert (tg["named_cases"], tg["cut_ok"]) == (6, 2)  # ok and wrong: the target's definition is unchanged
    assert tg["outcomes"]["sensitive"] == 1 and sum(tg["outcomes"].values()) == len(rs)
    md = summary_md(rs, "t", "note")
    assert "| 2 | chain2 | torque_limit | torque_limit | yes |" in md and "| sensitive |" in md


def test_shared_parameters_counted_once_beside_per_joint():
    """Whole-robot fits share one value among joints with identical actuators: the per-joint count (the
    target's definition, unchanged) repeats it, the distinct count takes it once; misnamed cases count
    in neither."""
    p = lambda j, fitted, truth=1.0: dict(  # noqa: E731
        joint=j,
        effect="coulomb_friction",
        param="friction",
        truth=truth,
        fitted=fitted,
        rel_error=abs(fitted - truth) / truth,
    )
    base = dict(family="whole_robot", gap_before=1.0, gap_after=0.1, cut=0.9, seconds=1.0)
    shared = dict(
        base,
        seed=1,
        truth=["coulomb_friction"],
        named=["coulomb_friction"],
        exact=True,
        params=[p(f"L{k}", 1.2) for k in range(6)],
    )
    own = dict(
        base,
        seed=2,
        family="chain2",
        truth=["coulomb_friction"],
        named=["coulomb_friction"],
        exact=True,
        params=[p("j0", 1.05), p("j1", 1.5, truth=2.0)],
    )
    wrong = dict(base, seed=3, truth=["delay"], named=["armature"], exact=False, params=[p("j0", 9.0)])
    tg = targets([shared, own, wrong])
    assert (tg["params"], tg["params_within_10pct"]) == (8, 1)
    assert (tg["params_distinct"], tg["params_distinct_within_10pct"]) == (3, 1)
    assert "counted once where joints share them (whole-robot logs): 1 / 3 within 10 %" in summary_md(
        [shared, own, wrong], "t", "note"
    )


def test_score_finds_a_shared_parameter_under_its_owner():
    """Backlash's rotor inertia is reported under series_elasticity when both are named (one rotor):
    the truth's backlash.rotor_inertia is scored against it (tuning seed 18 crashed the scorer here)."""
    truth = {"j0": {"backlash": {"width": 0.05, "rotor_inertia": 0.004}, "gain_scale": {"kp_scale": 1.7}}}
    case = Case(
        18, "chain2", truth, ["backlash", "gain_scale"], 0.01, 1e-4, 0, True, [1.0], [2.0], [], [], 10.0
    )
    effects = [
        {"name": "backlash", "params": {"width": {"j0": 0.048}}},
        {"name": "gain_scale", "params": {"kp_scale": {"j0": 1.7}}},
        {
            "name": "series_elasticity",
            "params": {"stiffness": {"j0": 228.0}, "rotor_inertia": {"j0": 0.0033}},
        },
    ]
    rep = {
        "effects": effects,
        "heldout_gap": {"gap_before": 0.1, "gap_after": 0.01, "score": "whole_recording"},
    }
    rep["noise_floor"] = 1e-4
    res = score(case, rep)
    assert not res["exact"] and res["named"] == ["backlash", "gain_scale", "series_elasticity"]
    by = {(p["effect"], p["param"]): p for p in res["params"]}
    assert by["backlash", "rotor_inertia"]["fitted"] == 0.0033 and by["backlash", "width"]["fitted"] == 0.048
    assert abs(by["backlash", "rotor_inertia"]["rel_error"] - 0.175) < 1e-9

    # a truth parameter no named effect reports: a clear error naming it, not a bare KeyError
    rep["effects"] = [{"name": "backlash", "params": {"width": {"j0": 0.048}}}]
    with pytest.raises(KeyError, match="backlash.rotor_inertia is in neither"):
        score(case, rep)


def test_benchmark_script_passes_segment_options_and_records_them(tmp_path, monkeypatch):
    # --segment / --max-segments reach the workflow's Options (checked before anything runs) and the
    # README's command line names them
    import sys

    from helom import REPO_ROOT

    sys.path.insert(0, str(REPO_ROOT))
    from scripts import sim2real_benchmark as sb

    seen = []

    def fake_run_case(seed, work, opts, keep=False):
        seen.append((opts.segment, opts.max_segments, opts.plots))
        return {"seed": seed, "family": "pendulum", "truth": [], "named": [], "exact": True, "seconds": 0.0}

    monkeypatch.setattr(sb, "run_case", fake_run_case)
    monkeypatch.setattr(sb, "summary_md", lambda results, title, note: note)
    out = tmp_path / "o"
    assert sb.main(["--seeds", "3", "--out", str(out), "--segment", "0.25", "--max-segments", "64"]) == 0
    assert seen == [(0.25, 64, False)]
    assert "--segment 0.25 --max-segments 64" in (out / "README.md").read_text()
    assert sb.main(["--seeds", "3", "--out", str(tmp_path / "bad"), "--max-segments", "0"]) == 2
    assert sb.main(["--seeds", "3", "--out", str(tmp_path / "bad"), "--val-split", "0"]) == 2
    assert not (tmp_path / "bad").exists()


def test_validation_segments_split_into_parts_that_cover_them():
    from helom.sim2real.dataset import Segment
    from helom.sim2real.segments import split_segments

    segs = [Segment(0, 10, 61), Segment(1, 0, 50)]
    assert split_segments(segs, 1) == segs
    parts = split_segments(segs, 2)
    assert parts == [Segment(0, 10, 36), Segment(0, 36, 61), Segment(1, 0, 25), Segment(1, 25, 50)]
    three = split_segments([Segment(2, 0, 4)], 3)  # parts shorter than 2 samples are dropped
    assert three == [Segment(2, 1, 3)]
