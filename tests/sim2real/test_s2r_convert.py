"""Converters of the real logs (read-only) to the measured-log format."""

import hashlib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from helom.sim2real.benches import SERVOS, bam_bench
from helom.sim2real.convert import convert_bam, convert_hebi
from helom.sim2real.recording import load_recording

REAL = Path(__file__).resolve().parents[2] / "data" / "real"  # the copy in the repository (data/README.md)


def _digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_bam(tmp_path):
    src = sorted((REAL / "bam_xl330").glob("*.json"))
    lift = next(p for p in src if "lift_and_drop" in p.read_text())
    before = _digest(lift)
    rec = load_recording(convert_bam(lift, tmp_path, bench_dir=tmp_path / "benches"))
    assert _digest(lift) == before
    assert rec.joint_names == ["pendulum"] and rec.qd is not None and rec.tau is None
    assert np.all(np.diff(rec.t) > 0) and 0.003 < rec.control_dt < 0.01
    assert 0.1 < rec.servo_on.mean() < 0.5  # lift_and_drop switches the servo off for the drop
    m = mujoco.MjModel.from_xml_path(str(rec.model_path))
    # the bench MJCF goes where it was asked to (not into the repository's assets/benches)
    assert Path(rec.model_path).resolve().parent == (tmp_path / "benches").resolve()
    assert m.body_mass.sum() == pytest.approx(rec.meta["mass"])
    kp = SERVOS["xl330"].kp(rec.meta["kp_firmware"], rec.meta["vin"])
    assert m.actuator_gainprm[0, 0] == pytest.approx(kp, rel=1e-6)


def test_sts3250_and_kp_mapping(tmp_path):
    src = sorted((REAL / "bam_sts3250").glob("*.json"))[0]
    rec = load_recording(convert_bam(src, tmp_path, bench_dir=tmp_path / "benches"))
    assert 0.01 < rec.control_dt < 0.03
    # documented mappings (helom/sim2real/benches.py)
    assert SERVOS["xl330"].kp(100, 7.4) == pytest.approx(0.4429, rel=1e-3)
    assert SERVOS["sts3250"].kp(32, 12.0) == pytest.approx(25.5, rel=1e-2)


def test_hebi(tmp_path):
    src = next((REAL / "hebi_x_series").glob("*.csv"))
    rec = load_recording(convert_hebi(src, tmp_path, bench_dir=tmp_path / "benches"))
    assert rec.tau is not None and rec.qd_cmd is not None and len(rec.t) == 999
    assert rec.t[0] == 0 and rec.t[-1] == pytest.approx(9.98, abs=0.01)
    # effort = -40 x deflection in this log (SOURCES.md): the logged torque is the spring's
    assert np.abs(rec.tau).max() < 0.1


def test_bam_bench_back_emf_outside_torque_limit(tmp_path):
    """A voltage-driven servo saturates its duty cycle, not its back-EMF: with a fitted torque limit
    the drive is clip(kp e) - kv qdot (the torque-speed line, zero at the no-load speed), not
    clip(kp e - kv qdot). Unsaturated, the bench is the same ideal PD servo as before."""
    from helom.sim2real.model_writer import write_updated_model
    from helom.sim2real.nominal import extract

    servo = SERVOS["sts3250"]
    kp, kv = servo.kp(32, 12.0), servo.kv()
    path = bam_bench("sts3250", 1.13, 0.12, 32, 12.0, tmp_path / "benches")

    def drive(m: mujoco.MjModel, e: float, v: float) -> float:
        d = mujoco.MjData(m)
        d.qpos[0], d.qvel[0] = 0.0, v
        d.ctrl[:] = 0.0
        d.ctrl[0] = e  # the position servo's target; a velocity actuator's is 0 (no qd_cmd)
        mujoco.mj_forward(m, d)
        return float(d.qfrc_actuator[0])

    m = mujoco.MjModel.from_xml_path(str(path))
    assert drive(m, 0.05, 2.0) == pytest.approx(kp * 0.05 - kv * 2.0, abs=1e-6)  # nominal: ideal PD
    nom = extract(m, ["pendulum"]).joints[0]
    assert nom.kvp == 0.0 and nom.kvv == pytest.approx(kv, rel=1e-7)  # the fitting simulator's split
    tau_max = 4.8
    cfg = {"pendulum": {"torque_limit": {"tau_max": tau_max}}}
    up, _ = write_updated_model(path, ["pendulum"], cfg, tmp_path / "updated.xml")
    mu = mujoco.MjModel.from_xml_path(str(up))
    # saturated at 5 rad/s: tau_max - kv v (was tau_max: no torque-speed slope, no speed limit)
    assert drive(mu, 1.0, 5.0) == pytest.approx(tau_max - kv * 5.0, abs=1e-4)
    assert drive(mu, 1.0, tau_max / kv) == pytest.approx(0.0, abs=1e-4)  # the no-load speed
    assert drive(mu, 0.05, 2.0) == pytest.approx(kp * 0.05 - kv * 2.0, abs=1e-4)  # unsaturated
