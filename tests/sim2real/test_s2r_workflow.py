"""The workflow on recordings from truth models with hidden effects (tests/sim2real/s2r_generator.py).

The workflow sees only the recordings and the nominal model; the truth parameters stay here.
"""

import json

import mujoco
import numpy as np
import pytest
from s2r_generator import make_case, random_effect

from helom.sim2real.effects import EFFECT_NAMES
from helom.sim2real.workflow import Options, run_workflow

CASES = {name: (name,) for name in EFFECT_NAMES}
CASES["delay+coulomb_friction"] = ("delay", "coulomb_friction")
CASES["series_elasticity+torque_limit"] = ("series_elasticity", "torque_limit")


def _run(tmp_path, names, seed):
    rng = np.random.default_rng(seed)
    truth = {n: random_effect(n, rng) for n in names}
    train, test = make_case(tmp_path / "data", truth, seed)
    report = run_workflow(train, tmp_path / "out", test, Options(plots=False), log=lambda *_: None)
    return truth, report


@pytest.mark.parametrize("case", list(CASES))
def test_names_hidden_effect(tmp_path, case):
    names = CASES[case]
    truth, rep = _run(tmp_path, names, seed=100 + list(CASES).index(case))
    named = [e["name"] for e in rep["effects"]]
    # exactly the hidden effect(s): a more flexible extra one must not get in by overfitting
    assert sorted(named) == sorted(names), (truth, rep["effects"])
    if len(names) == 1:
        assert named[0] == names[0]
    assert rep["gap_after"] <= 0.3 * rep["gap_before"], (rep["gap_before"], rep["gap_after"])
    # the written model loads and carries the effect
    for path in rep["updated_models"].values():
        mujoco.MjModel.from_xml_path(path)
    stored = json.loads((tmp_path / "out" / "report.json").read_text())
    assert stored["effects"] == rep["effects"] and (tmp_path / "out" / "report.md").exists()
    assert {c["added"] for c in stored["candidates"] if c["round"] == 1} == set(EFFECT_NAMES)
    assert all("heldout_rmse" in c for c in stored["candidates"] if c["round"] == 1)


def test_clean_data_names_nothing(tmp_path):
    _, rep = _run(tmp_path, (), seed=7)
    assert rep["effects"] == []
    assert rep["gap_after"] == rep["gap_before"] and rep["fallback"] is None
    assert not rep["gap_significant"]
