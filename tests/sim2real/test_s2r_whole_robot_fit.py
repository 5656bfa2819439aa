"""Whole-robot logs (floating base, ground contacts) are fitted with MuJoCo itself as the fitting
simulator (helom/sim2real/mjfit.py): on clean data its error is the replay's, and the workflow names a
hidden actuator effect of a walking robot with the right parameter."""

import dataclasses

import numpy as np
import pytest
from s2r_walk import make_walk_log

from helom.sim2real.mjfit import MjDataset, MjProblem
from helom.sim2real.recording import load_recording
from helom.sim2real.workflow import Options, engine_for, run_workflow

KP_SCALE = 0.6  # the hidden effect: walking servos 40 % softer than nominal


@pytest.fixture(scope="module")
def nominal_walk(tmp_path_factory):
    whole, _, _ = make_walk_log(tmp_path_factory.mktemp("walk"), seconds=2.0)
    return load_recording(whole)


def test_backend_is_exact_on_clean_data(nominal_walk):
    rec = nominal_walk
    engine = engine_for([rec])
    assert engine.name == "mujoco"
    data = MjDataset([rec])
    pb = MjProblem(data, data.segments([0], 0.4))
    sse, _, _ = pb.evaluate([{}])
    rmse = float(np.sqrt(sse.sum() / pb.weight_sum.sum()))
    # measured: 6e-9 rad (the replay of the nominal model from every segment's logged state);
    # the earlier per-joint simulator with a measured load stream: 0.017 rad
    assert rmse < 1e-6, rmse
    # a wrong model is not: 40 % softer servos
    soft = {j: {"gain_scale": {"kp_scale": KP_SCALE}} for j in rec.joint_names}
    assert float(np.sqrt(pb.evaluate([soft])[0].sum() / pb.weight_sum.sum())) > 1e-3
    # the model decides, not the log: a floating base goes to MuJoCo even without a logged base state
    assert engine_for([dataclasses.replace(rec, base_qpos=None, base_qvel=None)]).name == "mujoco"


def test_workflow_names_softer_servo(tmp_path):
    whole, _, _ = make_walk_log(tmp_path / "data", seconds=3.0, kp_scale=KP_SCALE)
    opts = Options(plots=False, segment=0.3, effects=("delay", "viscous_damping", "gain_scale"))
    rep = run_workflow([whole], tmp_path / "out", None, opts, log=lambda *_: None)
    assert rep["fitting_simulator"] == "mujoco"
    assert [e["name"] for e in rep["effects"]] == ["gain_scale"], rep["effects"]
    kp = np.array(list(rep["effects"][0]["params"]["kp_scale"].values()))
    msg = f"fitted kp_scale {kp.min():.4f}-{kp.max():.4f} (truth {KP_SCALE})"
    print(msg)
    assert np.all(np.abs(kp - KP_SCALE) < 0.02 * KP_SCALE), msg
    w = rep["windowed"]
    assert rep["heldout_gap"]["score"] == "windowed" and w["gap_after"] < 0.1 * w["gap_before"], w
