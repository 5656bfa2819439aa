"""The per-joint fitting simulator on whole-robot logs: the measured load of the rest of the robot
(helom/sim2real/load.py) lets it reproduce a walking robot's joints, and the fit then finds a hidden
actuator effect that the old per-joint path (no load) cannot."""

import copy
import dataclasses

import numpy as np
import pytest
from s2r_walk import make_walk_log

from helom.sim2real.fit import Dataset, Problem
from helom.sim2real.recording import load_recording
from helom.sim2real.workflow import Options, run_workflow

SEGMENT = 0.4  # s
# measured (MuJoCo 4.0.1, Warp 1.19 CPU): 3 s of the nominal walk, 0.4 s segments from the measured
# state: RMSE 0.0173 rad with the load, 0.114 rad without (the old path). The load's limit is the
# 50 Hz point samples of a servo torque that steps with every command (the load from the physics
# steps' own torques and accelerations gives 0.003 rad).
WITH_LOAD_MAX = 0.03
RATIO_MIN = 4.0
KP_SCALE = 0.6  # the hidden effect of the second test: walking servos 40 % softer than nominal


def _rmse(problem: Problem, cfgs: list[dict]) -> np.ndarray:
    sse, _, _ = problem.evaluate(cfgs)
    return np.sqrt(sse.sum(axis=1) / problem.weight_sum.sum())


def _without_load(rec):
    """The same log as the old per-joint path sees it: no base state, so no load."""
    return dataclasses.replace(rec, base_qpos=None, base_qvel=None)


@pytest.fixture(scope="module")
def nominal_walk(tmp_path_factory):
    whole, _, _ = make_walk_log(tmp_path_factory.mktemp("walk"), seconds=3.0, with_tau=True)
    return load_recording(whole)


def test_load_stream_reproduces_nominal_walk(nominal_walk):
    rec = nominal_walk
    assert rec.measured_load
    data = Dataset([rec])
    load = data.recs[0].load
    assert load is not None and not data.notes
    # the load is as large as the drive torque itself: the old path leaves out half the dynamics
    load_rms, tau_rms = np.sqrt(np.mean(load.tau_load**2)), np.sqrt(np.mean(rec.tau**2))
    assert load_rms > 0.5 * tau_rms, (load_rms, tau_rms)
    with_load = _rmse(Problem(data, data.segments([0], SEGMENT)), [{}])[0]
    old = Dataset([_without_load(rec)])
    assert old.recs[0].load is None
    without = _rmse(Problem(old, old.segments([0], SEGMENT)), [{}])[0]
    msg = f"segment RMSE with the load {with_load:.4g} rad, without {without:.4g} rad"
    print(msg)
    assert with_load < WITH_LOAD_MAX, msg
    assert without > RATIO_MIN * with_load, msg


def test_whole_robot_log_without_tau_keeps_old_path(nominal_walk):
    rec = dataclasses.replace(nominal_walk, tau=None)
    data = Dataset([rec])
    assert data.recs[0].load is None
    assert len(data.notes) == 1 and "without tau" in data.notes[0]


def test_load_stream_gradient(nominal_walk):
    """dL/d(kp_scale) through the rows driven by the load matches finite differences."""
    rec = nominal_walk.slice(0, 60)
    data = Dataset([rec])
    pb = Problem(data, data.segments([0], SEGMENT))
    joint = rec.joint_names[1]
    cfg = {joint: {"gain_mismatch": {"kp_scale": 0.8, "kd_scale": 1.0}}}
    _, g, _ = pb.evaluate([cfg], grad=True)
    fd = []
    for sgn in (1, -1):
        c = copy.deepcopy(cfg)
        c[joint]["gain_mismatch"]["kp_scale"] *= 1 + sgn * 1e-3
        fd.append(pb.evaluate([c])[0].sum())
    fd = (fd[0] - fd[1]) / (2e-3 * 0.8)
    assert g[0][joint]["gain_mismatch"]["kp_scale"] == pytest.approx(fd, rel=0.05)


def test_workflow_names_softer_servo_under_load(tmp_path):
    whole, _, _ = make_walk_log(tmp_path / "data", seconds=4.4, with_tau=True, kp_scale=KP_SCALE)
    rec = load_recording(whole)
    # the old path cannot see it: without the load, the truth fits worse than the nominal servo
    old = Dataset([_without_load(rec)])
    truth = {j: {"gain_mismatch": {"kp_scale": KP_SCALE, "kd_scale": 1.0}} for j in rec.joint_names}
    e_nom, e_truth = _rmse(Problem(old, old.segments([0], SEGMENT)), [{}, truth])
    assert e_truth > 0.9 * e_nom, (e_nom, e_truth)
    rep = run_workflow([whole], tmp_path / "out", None, Options(plots=False, iters=20), log=lambda *_: None)
    named = [e["name"] for e in rep["effects"]]
    assert named and named[0] == "gain_mismatch", rep["effects"]
    kp = np.array(list(rep["effects"][0]["params"]["kp_scale"].values()))
    msg = (
        f"fitted kp_scale median {np.median(kp):.3f} (range {kp.min():.3f}-{kp.max():.3f}, "
        f"truth {KP_SCALE}); "
        f"held-out gap {rep['gap_before']:.4g} -> {rep['gap_after']:.4g} rad"
    )
    print(msg)
    assert abs(np.median(kp) - KP_SCALE) < 0.08 and np.all(np.abs(kp - KP_SCALE) < 0.15), msg
    assert rep["gap_after"] < 0.5 * rep["gap_before"], msg
    assert rep["validation"]["load_stream_recordings"] == 1
    # whole-robot logs lead with the windowed score; the fitted servo wins it window by window
    w = rep["windowed"]
    print(
        f"windowed ({w['windows']} windows): {w['gap_before']:.4g} -> {w['gap_after']:.4g} rad, "
        f"p {w['p_value']:.2g}"
    )
    assert rep["heldout_gap"]["score"] == "windowed" and rep["heldout_gap"]["gap_after"] == w["gap_after"]
    assert w["gap_after"] < 0.5 * w["gap_before"] and w["p_value"] <= 0.01, w
