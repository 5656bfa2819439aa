"""The differentiable simulator reproduces MuJoCo's replay of the written MJCF, and its gradients
match finite differences."""

import copy

import numpy as np
import pytest

from helom.sim2real.benches import pendulum_xml
from helom.sim2real.fit import Dataset, Problem, Segment
from helom.sim2real.model_writer import updated_model
from helom.sim2real.recording import load_recording, save_recording
from helom.sim2real.replay import replay

EFFECTS = {
    "nominal": {},
    "delay": {"delay": {"delay": 0.013}},
    "coulomb_friction": {"coulomb_friction": {"friction": 0.05}},
    "viscous_damping": {"viscous_damping": {"damping": 0.05}},
    "armature": {"armature": {"armature": 0.004}},
    "torque_limit": {"torque_limit": {"tau_max": 0.3, "speed_slope": 0.05}},
    "gain_mismatch": {"gain_mismatch": {"kp_scale": 0.6, "kd_scale": 2.0}},
    "series_elasticity": {"series_elasticity": {"stiffness": 8.0, "rotor_inertia": 0.001}},
    "backlash": {"backlash": {"width": 0.05, "rotor_inertia": 0.001}},
    "delay+coulomb": {"delay": {"delay": 0.02}, "coulomb_friction": {"friction": 0.03}},
}


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("diffsim")
    (d / "bench.xml").write_text(pendulum_xml(0.5, 0.1, 2.0, 0.05, timestep=0.002))
    T = 250
    t = np.arange(T) * 0.01
    rng = np.random.default_rng(0)
    qc = np.repeat(rng.uniform(-1, 1, T // 25 + 1), 25)[:T, None] + 0.3 * np.sin(9.0 * t)[:, None]
    return d, t, qc


@pytest.mark.parametrize("name", list(EFFECTS))
def test_matches_mujoco(base, name):
    d, t, qc = base
    eff = {"pendulum": EFFECTS[name]}
    T = len(t)
    m = updated_model(d / "bench.xml", ["pendulum"], eff)
    r0 = load_recording(
        save_recording(d / "r0.npz", t, qc, np.zeros((T, 1)), ["pendulum"], d / "bench.xml", 0.01)
    )
    q1 = replay(m, r0) + 0.01 * np.sin(7 * t)[:, None]  # a moving start: rotor and velocity initialisation
    r1 = load_recording(save_recording(d / f"r_{name}.npz", t, qc, q1, ["pendulum"], d / "bench.xml", 0.01))
    q_mj = replay(m, r1)[:, 0]
    pb = Problem(Dataset([r1]), [Segment(0, 0, T)])
    P, _, modes = pb.rows_for([eff])
    traj = pb._sim(modes).trajectory(P)[:, 0]
    q_wp = np.interp(t / 0.002, np.arange(len(traj)), traj)
    assert np.abs(q_wp - q_mj).max() < 5e-4, np.abs(q_wp - q_mj).max()


@pytest.mark.parametrize(
    "name,param",
    [
        ("delay", "delay"),
        ("coulomb_friction", "friction"),
        ("series_elasticity", "stiffness"),
        ("backlash", "width"),
    ],
)
def test_gradient(base, name, param):
    d, t, qc = base
    T = len(t)
    eff = copy.deepcopy(EFFECTS[name])
    m = updated_model(d / "bench.xml", ["pendulum"], {"pendulum": eff})
    r0 = load_recording(
        save_recording(d / "g0.npz", t, qc, np.zeros((T, 1)), ["pendulum"], d / "bench.xml", 0.01)
    )
    q = replay(m, r0)
    rec = load_recording(save_recording(d / f"g_{name}.npz", t, qc, q, ["pendulum"], d / "bench.xml", 0.01))
    data = Dataset([rec])
    pb = Problem(data, data.segments([0], 0.5))
    e, p = name, param
    eff[e][p] *= 0.8  # away from the truth, where the gradient is informative
    _, g, _ = pb.evaluate([{"pendulum": eff}], grad=True)
    fd = []
    for sgn in (1, -1):
        c = copy.deepcopy(eff)
        c[e][p] *= 1 + sgn * 1e-3
        fd.append(pb.evaluate([{"pendulum": c}])[0].sum())
    fd = (fd[0] - fd[1]) / (2e-3 * eff[e][p])
    assert g[0]["pendulum"][e][p] == pytest.approx(fd, rel=0.05)
