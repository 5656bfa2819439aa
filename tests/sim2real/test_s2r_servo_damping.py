"""servo_damping (effects.py): the servo controller's own damping, on only with the servo. It is a
candidate only when the training data hold servo-off samples (effects.SERVO_OFF_MIN); there, on a
truth whose extra damping is the servo's, it is named and joint damping (viscous_damping) is not the
better fit, since joint damping also brakes the torque-off free swing."""

from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from s2r_generator import CONTROL_DT, KV, _xml, measure, simulate

from helom.sim2real.effects import SERVO_OFF_MIN, offered
from helom.sim2real.recording import load_recordings, save_recording
from helom.sim2real.workflow import Options, run_workflow

KD = 0.1  # Nm s/rad, the truth's servo damping (nominal servo kv 0.05)


def _rec(n: int, off: int | None):
    servo_on = None if off is None else np.r_[np.zeros(off), np.ones(n - off)][:, None]
    return SimpleNamespace(t=np.arange(n) * CONTROL_DT, servo_on=servo_on)


def test_offered_only_with_servo_off_data():
    names = ["viscous_damping", "servo_damping"]
    n_off = int(np.ceil(SERVO_OFF_MIN * 1000))
    for recs, ok in (
        ([_rec(1000, None)], False),  # no servo_on signal
        ([_rec(1000, 0)], False),  # servo on throughout
        ([_rec(1000, n_off - 20)], False),  # 3 %
        ([_rec(1000, n_off + 20), _rec(1000, None)], False),  # 3.5 % of all samples
        ([_rec(1000, n_off)], True),
        ([_rec(1000, 300), _rec(1000, None)], True),
    ):
        got, why = offered(names, recs)
        assert ("servo_damping" in got) == ok, (recs, got)
        assert "viscous_damping" in got and (ok or "servo_damping" in why)


def _lift_and_drop(rng: np.random.Generator, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Random holds with the servo on, then the torque off from a raised pose (a free swing of 1 s),
    then on again: BAM's lift_and_drop in short."""
    t = np.arange(0.0, duration, CONTROL_DT)
    cmd, i = np.zeros_like(t), 0
    while i < len(t):
        n = int(rng.uniform(0.15, 0.5) / CONTROL_DT)
        cmd[i : i + n] = rng.uniform(-1.0, 1.0)
        i += n
    t_off = rng.uniform(1.0, 1.5)
    up = (t >= t_off - 0.6) & (t < t_off + 1.0)
    cmd[up] = rng.choice([-1.0, 1.0]) * rng.uniform(0.9, 1.2)
    on = np.where((t >= t_off) & (t < t_off + 1.0), 0.0, 1.0)
    return cmd, on


def _case(out, seed: int, n_train: int = 3, duration: float = 3.5):
    out.mkdir(parents=True, exist_ok=True)
    (out / "nominal.xml").write_text(_xml({}))
    truth = _xml({"servo_damping": {"kd": KD}})
    rng = np.random.default_rng(seed)
    paths = []
    for k in range(n_train + 1):
        cmd, on = _lift_and_drop(rng, duration)
        q = measure(simulate(truth, cmd, on), rng)
        t = np.arange(len(cmd)) * CONTROL_DT
        p = out / f"drop_{k}.npz"
        save_recording(
            p, t, cmd[:, None], q[:, None], ["pendulum"], "nominal.xml", CONTROL_DT, servo_on=on[:, None]
        )
        paths.append(p)
    return paths[:n_train], paths[n_train:]


def test_servo_damping_recovered_with_servo_off_segments(tmp_path):
    train, test = _case(tmp_path / "data", seed=5)
    recs = load_recordings(train)
    assert 0.2 < np.mean([(r.servo_on == 0).mean() for r in recs]) < 0.4
    # the same recordings without their servo-off signal: servo_damping is no candidate
    for r in recs:
        r.servo_on = None
    assert "servo_damping" not in offered(["viscous_damping", "servo_damping"], recs)[0]

    opts = Options(plots=False, effects=("viscous_damping", "servo_damping"), iters=60)
    rep = run_workflow(train, tmp_path / "out", test, opts, log=lambda *_: None)
    assert [e["name"] for e in rep["effects"]] == ["servo_damping"], rep["effects"]
    assert rep["effects"][0]["params"]["kd"] == pytest.approx(KD, rel=0.1), rep["effects"]
    assert rep["gap_after"] < 0.3 * rep["gap_before"], (rep["gap_before"], rep["gap_after"])
    r1 = {c["added"]: c for c in rep["candidates"] if c["round"] == 1}
    assert set(r1) == {"viscous_damping", "servo_damping"}
    # joint damping brakes the free swing too: the worse fit, on validation and held-out data
    assert r1["servo_damping"]["val_rmse"] < 0.7 * r1["viscous_damping"]["val_rmse"], r1
    assert r1["servo_damping"]["heldout_rmse"] < 0.7 * r1["viscous_damping"]["heldout_rmse"], r1
    # the written model: the servo's kv grew by kd; the joint has no damping
    (path,) = rep["updated_models"].values()
    m = mujoco.MjModel.from_xml_path(path)
    # (MuJoCo's XML writer keeps 6 significant digits: 0.14999038... is written 0.14999)
    assert -m.actuator_biasprm[0, 2] == pytest.approx(KV + rep["effects"][0]["params"]["kd"], rel=1e-5)
    assert m.dof_damping[0] == 0.0
