"""The workflow on recordings from truth models with hidden effects (tests/sim2real/s2r_generator.py:
a pendulum; benchmark.py: a two-joint arm). The workflow sees only the recordings and the nominal
model; the truth parameters stay here. The benchmark (docs/sim2real/benchmark/) runs the full
library on held-out seeds; these cases are small."""

import json

import mujoco
import numpy as np
import pytest
from s2r_generator import make_case, random_effect

from helom.sim2real.benchmark import draw_case
from helom.sim2real.effects import EFFECT_NAMES
from helom.sim2real.workflow import Options, run_workflow

QUIET = dict(log=lambda *_: None)


def _run(tmp_path, names, seed, **kw):
    rng = np.random.default_rng(seed)
    truth = {n: random_effect(n, rng) for n in names}
    train, test = make_case(tmp_path / "data", truth, seed)
    report = run_workflow(train, tmp_path / "out", test, Options(plots=False, **kw), **QUIET)
    return truth, report


def test_names_pair_of_hidden_effects(tmp_path):
    names = ("delay", "coulomb_friction")
    truth, rep = _run(tmp_path, names, seed=101)
    named = [e["name"] for e in rep["effects"]]
    # exactly the hidden effects: a more flexible extra one must not get in by overfitting
    assert sorted(named) == sorted(names), (truth, rep["effects"])
    assert rep["gap_after"] <= 0.3 * rep["gap_before"], (rep["gap_before"], rep["gap_after"])
    fitted = {e["name"]: e["params"] for e in rep["effects"]}
    for e, p in truth.items():
        for k, v in p.items():
            assert fitted[e][k] == pytest.approx(v, rel=0.1), (e, k, fitted[e][k], v)
    for path in rep["updated_models"].values():
        mujoco.MjModel.from_xml_path(path)  # the written model loads
    stored = json.loads((tmp_path / "out" / "report.json").read_text())
    assert stored["effects"] == rep["effects"] and (tmp_path / "out" / "report.md").exists()
    # every effect but servo_damping, which needs servo-off samples (effects.SERVO_OFF_MIN)
    round1 = {c["added"] for c in stored["candidates"] if c["round"] == 1}
    assert round1 == set(EFFECT_NAMES) - {"servo_damping"}
    assert set(stored["validation"]["not_offered"]) == {"servo_damping"}
    assert all("heldout_rmse" in c for c in stored["candidates"] if c["round"] == 1)
    assert stored["fitting_simulator"] == "warp_chain"
    # one operating point: no held-out-point test follows, so forward selection decides at alpha
    assert stored["operating_points"]["axis"] is None
    assert stored["validation"]["alpha_forward"] == Options().alpha


def test_clean_data_names_nothing(tmp_path):
    _, rep = _run(tmp_path, (), seed=7, effects=("delay", "coulomb_friction", "armature", "gain_scale"))
    assert rep["effects"] == []
    assert rep["gap_after"] == rep["gap_before"] and rep["fallback"] is None
    assert not rep["gap_significant"]


def test_two_joint_arm_coulomb(tmp_path):
    """A benchmark case (a tuning seed, not a held-out one): coupled two-joint arm, dry friction on
    both joints, recordings at two servo gains; the held-out operating-point test runs."""
    case = draw_case(24, tmp_path / "data", duration=2.5)
    assert case.family == "chain2" and case.names == ["coulomb_friction"], (case.family, case.names)
    opts = Options(
        plots=False, effects=("coulomb_friction", "viscous_damping", "gain_scale", "load_friction")
    )
    rep = run_workflow(case.train, tmp_path / "out", case.test, opts, **QUIET)
    assert [e["name"] for e in rep["effects"]] == ["coulomb_friction"], rep["effects"]
    assert rep["gap_after"] <= 0.3 * rep["gap_before"], (rep["gap_before"], rep["gap_after"])
    fr = rep["effects"][0]["params"]["friction"]
    for j, v in case.effects.items():
        assert fr[j] == pytest.approx(v["coulomb_friction"]["friction"], rel=0.1), (j, fr[j], v)
    ops = rep["operating_points"]
    assert ops["axis"] == "model" and ops["kept"] == ["coulomb_friction"], ops
    # two servo gains: forward selection screens at screen_alpha, the held-out-point test confirms
    assert rep["validation"]["alpha_forward"] == opts.screen_alpha > opts.alpha
