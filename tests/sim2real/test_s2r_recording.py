"""Malformed recordings: each gives a RecordingError naming the file and the field; nothing is written."""

import json
from pathlib import Path

import numpy as np
import pytest

from helom.sim2real.benches import pendulum_xml
from helom.sim2real.recording import RecordingError, load_recording, save_recording
from helom.sim2real.workflow import run_workflow

T = 50


def _write(tmp: Path, name: str = "rec.npz", **over) -> Path:
    (tmp / "bench.xml").write_text(pendulum_xml(0.5, 0.1, 2.0, 0.05))
    t = np.arange(T) * 0.01
    arrays = {"t": t, "q_cmd": np.zeros((T, 1)), "q": np.zeros((T, 1))}
    meta = {"joint_names": ["pendulum"], "model": "bench.xml", "control_dt": 0.01}
    meta.update(over.pop("meta_over", {}))
    for k in over.pop("drop", []):
        arrays.pop(k, None)
        meta.pop(k, None)
    arrays.update(over)
    path = tmp / name
    np.savez(path, meta=np.array(json.dumps(meta)), **{k: v for k, v in arrays.items() if v is not None})
    return path


def test_valid_roundtrip(tmp_path):
    p = save_recording(
        tmp_path / "ok.npz",
        np.arange(T) * 0.01,
        np.zeros((T, 1)),
        np.zeros((T, 1)),
        ["pendulum"],
        _write(tmp_path).parent / "bench.xml",
        0.01,
        qd=np.zeros((T, 1)),
    )
    rec = load_recording(p)
    assert rec.q.shape == (T, 1) and rec.qd is not None and rec.control_dt == 0.01
    assert rec.model_path == (tmp_path / "bench.xml").resolve()


BAD = {
    "missing_q": (dict(drop=["q"]), "q"),
    "missing_meta_key": (dict(drop=["control_dt"]), "meta.control_dt"),
    "wrong_shape": (dict(q=np.zeros((T, 2))), "q"),
    "wrong_shape_optional": (dict(tau=np.zeros((T - 1, 1))), "tau"),
    "nan": (dict(q_cmd=np.where(np.arange(T)[:, None] == 7, np.nan, 0.0)), "q_cmd"),
    "time_not_increasing": (dict(t=np.r_[np.arange(T - 1) * 0.01, 0.2]), "t"),
    "unknown_joint": (dict(meta_over={"joint_names": ["elbow"]}), "meta.joint_names"),
    "model_missing": (dict(meta_over={"model": "nothere.xml"}), "meta.model"),
    "bad_control_dt": (dict(meta_over={"control_dt": -1}), "meta.control_dt"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_malformed(tmp_path, case):
    over, field = BAD[case]
    p = _write(tmp_path, **over)
    with pytest.raises(RecordingError) as e:
        load_recording(p)
    assert e.value.field == field
    assert str(p) in str(e.value) and f"'{field}'" in str(e.value)


def test_model_that_does_not_load(tmp_path):
    p = _write(tmp_path)
    (tmp_path / "bench.xml").write_text("<mujoco><worldbody><body><joint name='pendulum'</mujoco>")
    with pytest.raises(RecordingError) as e:
        load_recording(p)
    assert e.value.field == "meta.model" and "MuJoCo cannot load" in str(e.value)


def test_meta_not_json(tmp_path):
    p = tmp_path / "r.npz"
    np.savez(p, t=np.arange(3.0), q_cmd=np.zeros((3, 1)), q=np.zeros((3, 1)), meta=np.array("{not json"))
    with pytest.raises(RecordingError, match="'meta'"):
        load_recording(p)


def test_workflow_writes_nothing_on_bad_input(tmp_path):
    good = _write(tmp_path, "good.npz")
    bad = _write(tmp_path, "bad.npz", q=np.zeros((T, 3)))
    out = tmp_path / "out"
    with pytest.raises(RecordingError, match="bad.npz"):
        run_workflow([good, bad], out)
    assert not out.exists()


def test_cli_reports_error(tmp_path, capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "sim2real_gap", Path(__file__).resolve().parents[2] / "scripts" / "sim2real_gap.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    bad = _write(tmp_path, "bad.npz", drop=["q_cmd"])
    assert mod.main([str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "q_cmd" in capsys.readouterr().err and not (tmp_path / "o").exists()
