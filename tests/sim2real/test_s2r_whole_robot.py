"""Whole-robot replay: a recording of the nominal Daisy walking-in-place on a floor (plain MuJoCo) is
reproduced by the replay from its logged base state, in the floor scene; without the new fields
(the old per-joint path: floating base at qpos0, no floor) it is not."""

import json

import mujoco
import numpy as np
import pytest
from s2r_walk import OTHER, make_walk_log

from helom import DAISY_XML
from helom.sim2real.recording import RecordingError, load_recording
from helom.sim2real.replay import replay_signals, rmse

SECONDS = 1.5
# measured (MuJoCo 4.0.1): whole-robot replay RMSE 5e-9 rad, old path 0.095 rad. Bound: 1e-3 rad,
# which fails for a base start 1 cm off (5.5e-3), the base velocity not restored (3.1e-3), or the
# front legs' servos held at their start pose instead of their logged targets (9.6e-3)
WHOLE_MAX = 1e-3
RATIO_MIN = 5.0


def _make_log(tmp_path):
    return make_walk_log(tmp_path, SECONDS)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    return _make_log(tmp_path_factory.mktemp("whole"))


def test_whole_robot_replay_reproduces_nominal_walk(logs):
    whole, old, arr = logs
    rw, ro = load_recording(whole), load_recording(old)
    assert rw.whole_robot and rw.floor and rw.other_joints == OTHER
    assert not ro.whole_robot and not ro.floor and ro.model_path == DAISY_XML.resolve()
    assert rw.model_path != ro.model_path  # the floor scene
    # the base really is loaded by the floor: it stands (no free fall) and moves
    assert arr["base_qpos"][:, 2].min() > 0.1
    assert np.ptp(arr["q"], axis=0).max() > 0.1
    mw = mujoco.MjModel.from_xml_path(str(rw.model_path))
    mo = mujoco.MjModel.from_xml_path(str(ro.model_path))
    e_whole = rmse(replay_signals(mw, rw)["q"], rw.q)
    e_old = rmse(replay_signals(mo, ro)["q"], ro.q)
    print(f"whole-robot replay RMSE {e_whole:.3g} rad, old path {e_old:.3g} rad")
    assert e_whole < WHOLE_MAX
    assert e_old > RATIO_MIN * e_whole
    assert e_old > 0.02
    # a held-out tail starts from its own measured whole-robot state
    tail = rw.slice(30, len(rw.t))
    assert rmse(replay_signals(mw, tail)["q"], tail.q) < WHOLE_MAX
    # replaying a floor recording in a model without the floor is refused
    with pytest.raises(ValueError, match="ground"):
        replay_signals(mo, rw)


def _rewrite(src, dst, **over):
    with np.load(src) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    meta.update(over.pop("meta_over", {}))
    data["meta"] = np.array(json.dumps(meta))
    data.update(over)
    np.savez(dst, **data)
    return dst


@pytest.mark.parametrize(
    "fld, make",
    [
        ("base_qpos", lambda a: a["base_qpos"][:, :6]),
        ("base_qpos", lambda a: np.where(np.arange(7) == 2, np.nan, a["base_qpos"])),
        ("base_qvel", lambda a: a["base_qvel"][:-1]),
        ("base_qpos", lambda a: np.zeros_like(a["base_qpos"])),
        ("q_other", lambda a: a["q_other"][:, :3]),
    ],
)
def test_malformed_whole_robot_fields(logs, tmp_path, fld, make):
    whole, _, arr = logs
    bad = _rewrite(whole, tmp_path / "bad.npz", **{fld: make(arr)})
    with pytest.raises(RecordingError) as e:
        load_recording(bad)
    assert e.value.field == fld and str(bad) in str(e.value)


def test_malformed_whole_robot_meta(logs, tmp_path):
    whole, _, _ = logs
    with np.load(whole) as z:
        data = {k: z[k] for k in z.files if k != "base_qvel"}
    np.savez(tmp_path / "half.npz", **data)
    with pytest.raises(RecordingError, match="base_qvel"):
        load_recording(tmp_path / "half.npz")
    p = _rewrite(whole, tmp_path / "f.npz", meta_over={"floor": "yes"})
    with pytest.raises(RecordingError) as e:
        load_recording(p)
    assert e.value.field == "meta.floor"
    p = _rewrite(whole, tmp_path / "o.npz", meta_over={"other_joints": OTHER[:-1] + ["nope"]})
    with pytest.raises(RecordingError, match="nope"):
        load_recording(p)
