"""The pair step of the forward selection (selection.py): when no single effect passes a round, pairs
of the round's best singles are judged by the same criterion and a passing pair is added as one step.

The plant: the generator's pendulum turned horizontal (no gravity, so no static sag tells the servo's
gain apart), whose truth has a stiffer servo (gain_scale) on a heavier rotor (armature) with the same
natural frequency: the pair only lowers the servo's damping ratio. Alone, a gain scale or an armature
moves the natural frequency off the truth's, so neither passes; the pair names both, with the truth's
values. A clean recording of the same plant still names nothing."""

from pathlib import Path

import numpy as np
import pytest
from s2r_generator import CONTROL_DT, INERTIA, _xml, excitation, measure, simulate

from helom.sim2real.recording import save_recording
from helom.sim2real.workflow import Options, run_workflow

KP_SCALE, ARMATURE = 2.5, 1.5 * INERTIA  # (I + armature) / I = kp scale: the same natural frequency
LIBRARY = ("armature", "gain_scale", "viscous_damping")


def _horizontal(xml: str) -> str:
    return xml.replace('integrator="implicitfast"', 'integrator="implicitfast" gravity="0 0 0"')


def _case(out: Path, effects: dict, seed: int = 1, duration: float = 4.0):
    out.mkdir(parents=True, exist_ok=True)
    (out / "nominal.xml").write_text(_horizontal(_xml({})))
    truth = _horizontal(_xml(effects))
    rng = np.random.default_rng(seed)
    paths = []
    for kind in ("chirp", "steps", "holds", "holds"):
        cmd = excitation(kind, rng, duration)
        q = measure(simulate(truth, cmd), rng)
        p = out / f"{kind}_{len(paths)}.npz"
        t = np.arange(len(cmd)) * CONTROL_DT
        save_recording(p, t, cmd[:, None], q[:, None], ["pendulum"], "nominal.xml", CONTROL_DT)
        paths.append(p)
    return paths[:3], paths[3:]


def _run(tmp_path: Path, effects: dict, **kw) -> dict:
    train, test = _case(tmp_path / "data", effects)
    opts = Options(plots=False, effects=LIBRARY, iters=60, **kw)
    return run_workflow(train, tmp_path / "out", test, opts, log=lambda *_: None)


TRUTH = {"gain_scale": {"kp_scale": KP_SCALE}, "armature": {"armature": ARMATURE}}


def test_pair_named_where_no_single_passes(tmp_path):
    assert Options().pair_top == 3  # on by default
    rep = _run(tmp_path, TRUTH)
    singles = [c for c in rep["candidates"] if c["round"] == 1 and c["step"] == "add"]
    pairs = [c for c in rep["candidates"] if c["round"] == 1 and c["step"] == "add pair"]
    assert {c["added"] for c in singles} == set(LIBRARY)
    assert not any(c["significant"] for c in singles), singles
    assert len(pairs) == 3, pairs  # every pair of the 3 best singles
    won = {c["added"]: c for c in pairs}
    best = won.get("gain_scale + armature") or won["armature + gain_scale"]
    assert best["significant"] and best["val_improvement"] >= 0.1 and best["p_value"] <= 0.01, best
    assert rep["rounds"][0]["accepted"] and "+" in rep["rounds"][0]["best"], rep["rounds"]
    named = {e["name"]: e["params"] for e in rep["effects"]}
    assert set(named) == {"gain_scale", "armature"}, rep["effects"]
    assert named["gain_scale"]["kp_scale"] == pytest.approx(KP_SCALE, rel=0.1)
    assert named["armature"]["armature"] == pytest.approx(ARMATURE, rel=0.1)
    assert rep["gap_after"] < 0.3 * rep["gap_before"], (rep["gap_before"], rep["gap_after"])
    # the report's candidates table labels the pair step
    assert "| 1 | add pair " in (tmp_path / "out" / "report.md").read_text()

    # without the pair step the same data name nothing: the forward-selection weakness it fixes
    off = _run(tmp_path / "off", TRUTH, pair_top=0)
    assert off["effects"] == [] and not [c for c in off["candidates"] if c["step"] == "add pair"]


def test_clean_recording_names_nothing_with_pairs(tmp_path):
    rep = _run(tmp_path, {})
    assert rep["effects"] == [], rep["effects"]
    pairs = [c for c in rep["candidates"] if c["step"] == "add pair"]
    assert pairs and not any(c["significant"] for c in pairs), pairs
