"""The fitting simulator (Warp chain dynamics) reproduces MuJoCo's replay of the written MJCF on
chains of 1-3 joints (a pendulum, a planar and a spatial arm, a Daisy leg on a stand), with every
effect of the library; its gradients match finite differences."""

import copy

import mujoco
import numpy as np
import pytest

from helom.sim2real.benches import pendulum_xml
from helom.sim2real.chain import ChainError, chains
from helom.sim2real.dataset import Dataset, Problem, Segment
from helom.sim2real.effects import LIBRARY, Scales
from helom.sim2real.fit import SPRING_OMEGA_H, project
from helom.sim2real.model_writer import updated_model
from helom.sim2real.plants import _arm_spec, _daisy_spec, _draw_links
from helom.sim2real.recording import load_recording, save_recording
from helom.sim2real.replay import replay

EFFECTS = {
    "nominal": {},
    "delay": {"delay": {"delay": 0.013}},
    "coulomb_friction": {"coulomb_friction": {"friction": 0.05}},
    "viscous_damping": {"viscous_damping": {"damping": 0.05}},
    "armature": {"armature": {"armature": 0.004}},
    "torque_limit": {"torque_limit": {"tau_max": 0.3}},
    "gain_scale": {"gain_scale": {"kp_scale": 0.6}},
    "series_elasticity": {"series_elasticity": {"stiffness": 8.0, "rotor_inertia": 0.001}},
    "backlash": {"backlash": {"width": 0.05, "rotor_inertia": 0.001}},
    "stribeck_friction": {
        "coulomb_friction": {"friction": 0.02},
        "stribeck_friction": {"static": 0.04, "velocity": 0.3},
    },
    "load_friction": {"load_friction": {"coefficient": 0.1}},
    "delay+coulomb": {"delay": {"delay": 0.02}, "coulomb_friction": {"friction": 0.03}},
}
# measured (MuJoCo 4.0.1, Warp 1.19 CPU, float64): 1e-16-1e-14 rad for rigid effects on every chain,
# up to 1e-8 rad with a rotor. The bound fails for the old per-joint simulator (0.2 rad on 2 joints),
# for a rotor joint that keeps the model's default joint damping (2e-2 rad on the Daisy leg) and for
# friction rows solved one by one instead of together
TOL = {"series_elasticity": 1e-6, "backlash": 1e-6}
TOL_RIGID = 1e-6


def _chain_models(root):
    rng = np.random.default_rng(4)
    out = {}
    (root / "pendulum.xml").write_text(pendulum_xml(0.5, 0.1, 2.0, 0.05, timestep=0.002))
    out["pendulum"] = (root / "pendulum.xml", ["pendulum"], None, 1.0)
    for n, spatial in ((2, False), (3, True)):
        links = _draw_links(rng, n, spatial)
        p = root / f"arm{n}.xml"
        spec = _arm_spec(links, 0.002, 1.0, spatial)
        spec.compile()
        p.write_text(spec.to_xml())
        out[f"arm{n}"] = (p, [f"j{k}" for k in range(n)], None, 1.0)
    p = root / "daisy_leg.xml"
    spec = _daisy_spec(1.0, False)
    spec.compile()
    p.write_text(spec.to_xml())
    out["daisy_leg"] = (p, ["L2_J1_base", "L2_J2_shoulder", "L2_J3_elbow"], "mid", 10.0)
    return out


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    return _chain_models(tmp_path_factory.mktemp("chains"))


def _scaled(eff: dict, k: float) -> dict:
    """Effects for a plant k times stronger (torques, inertias; springs k^2 with rotors k times
    heavier, so the rotor still integrates at the Daisy's 5 ms step); delays, widths, ratios unscaled."""
    keep = {"delay", "width", "kp_scale", "coefficient", "velocity"}
    out = {e: {p: v if p in keep else v * k for p, v in ps.items()} for e, ps in eff.items()}
    for e in ("series_elasticity", "backlash"):
        if e in out:
            out[e]["rotor_inertia"] = eff[e]["rotor_inertia"] * 4 * k
    if "series_elasticity" in out:
        out["series_elasticity"]["stiffness"] = eff["series_elasticity"]["stiffness"] * k * k
    if "torque_limit" in out:
        out["torque_limit"]["tau_max"] = eff["torque_limit"]["tau_max"] * 4 * k  # holds the leg up
    return out


def _recording(tmp, path, joints, center, eff, name, T=250, dt=0.01):
    m0 = mujoco.MjModel.from_xml_path(str(path))
    ids = [mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
    mid = np.array([m0.jnt_range[i].mean() if center else 0.0 for i in ids])
    t = np.arange(T) * dt
    rng = np.random.default_rng(0)
    J = len(joints)
    qc = (
        mid
        + np.repeat(rng.uniform(-0.3, 0.3, (T // 25 + 1, J)), 25, axis=0)[:T]
        + 0.3 * np.sin(9.0 * t)[:, None]
    )
    m = updated_model(path, joints, {j: eff for j in joints})
    r0 = load_recording(save_recording(tmp / f"{name}_0.npz", t, qc, np.tile(mid, (T, 1)), joints, path, dt))
    q1 = replay(m, r0) + 0.01 * np.sin(7 * t)[:, None]  # a moving start: rotor and velocity initialisation
    return m, load_recording(save_recording(tmp / f"{name}.npz", t, qc, q1, joints, path, dt))


@pytest.mark.parametrize("effect", list(EFFECTS))
@pytest.mark.parametrize("plant", ["pendulum", "arm2", "arm3", "daisy_leg"])
def test_matches_mujoco(models, tmp_path, plant, effect):
    path, joints, center, k = models[plant]
    eff = _scaled(EFFECTS[effect], k)
    m, rec = _recording(tmp_path, path, joints, center, eff, f"{plant}_{effect}")
    q_mj = replay(m, rec)
    cfg = {j: eff for j in joints}
    pb = Problem(Dataset([rec]), [Segment(0, 0, len(rec.t))])
    P, _, modes = pb.rows_for([cfg])
    traj = pb._sim(modes).trajectory(P)
    h = m.opt.timestep
    err = np.zeros(len(rec.t))
    for ci, ch in enumerate(pb.data.chains):
        for kk, j in enumerate(ch.cols):
            q_wp = np.interp(rec.t / h, np.arange(len(traj)), traj[:, ci, kk])
            err = np.maximum(err, np.abs(q_wp - q_mj[:, j]))
    assert np.ptp(q_mj, axis=0).max() > 0.3  # the joints really move
    tol = TOL.get(effect, TOL_RIGID)
    assert err[:50].max() < tol, err[:50].max()
    # a dead band's impacts can make the motion chaotic: MuJoCo then disagrees with itself started
    # a little away (arm3 + backlash: 1e-13 rad grows to 0.05 rad in 2.5 s); past the first 0.5 s the
    # bound is 100x its disagreement with itself started 1e-10 rad away
    rec.q[0] += 1e-10
    chaos = float(np.abs(replay(m, rec) - q_mj).max())
    assert err.max() < max(tol, 100 * chaos), (err.max(), chaos)


@pytest.mark.parametrize(
    "name,param",
    [
        ("delay", "delay"),
        ("coulomb_friction", "friction"),
        ("armature", "armature"),
        ("series_elasticity", "stiffness"),
        ("backlash", "width"),
        ("stribeck_friction", "static"),
        ("load_friction", "coefficient"),
    ],
)
def test_gradient(models, tmp_path, name, param):
    path, joints, center, _ = models["arm2"]
    eff = copy.deepcopy(EFFECTS[name])
    _, rec = _recording(tmp_path, path, joints, center, eff, f"g_{name}")
    data = Dataset([rec])
    pb = Problem(data, data.segments([0], 0.5))
    cfg = {j: copy.deepcopy(eff) for j in joints}
    cfg[joints[1]][name][param] *= 0.8  # away from the truth, where the gradient is informative
    _, g, _ = pb.evaluate([cfg], grad=True)
    fd = []
    for sgn in (1, -1):
        c = copy.deepcopy(cfg)
        c[joints[1]][name][param] *= 1 + sgn * 1e-4
        fd.append(pb.evaluate([c])[0].sum())
    fd = (fd[0] - fd[1]) / (2e-4 * cfg[joints[1]][name][param])
    assert abs(fd) > 0
    assert g[0][joints[1]][name][param] == pytest.approx(fd, rel=0.02)


def test_chain_errors(models):
    path, joints, _, _ = models["arm3"]
    m = mujoco.MjModel.from_xml_path(str(path))
    with pytest.raises(ChainError, match="j1"):  # the middle joint moves the others: must be recorded
        chains(m, ["j0", "j2"], path)
    chs = chains(m, ["j2", "j0", "j1"], path)
    assert len(chs) == 1 and chs[0].cols == [1, 2, 0]
    md = mujoco.MjModel.from_xml_path(str(models["daisy_leg"][0]))
    legs = chains(
        md, ["L1_J1_base", "L1_J2_shoulder", "L1_J3_elbow", "L4_J1_base", "L4_J2_shoulder", "L4_J3_elbow"]
    )
    assert [c.cols for c in legs] == [[0, 1, 2], [3, 4, 5]]  # legs on a fixed base do not couple


def test_spring_bound_admits_stiff_transmissions(models, tmp_path):
    """project() clamps a transmission spring at omega h = SPRING_OMEGA_H (1.9), not at the old 0.5 or
    1.0, which excluded springs that MuJoCo and the fitting simulator integrate alike."""
    path, joints, center, _ = models["arm2"]
    _, rec = _recording(tmp_path, path, joints, center, {}, "bound")
    data = Dataset([rec])
    scales = data.scales([0])
    h, jm = data.timestep, 1e-3
    k_at = [(w / h) ** 2 / (1 / jm + 1 / s.inertia) for w, s in zip((1.5, 1.9), scales, strict=True)]
    cfg = {
        joints[0]: {"series_elasticity": {"stiffness": k_at[0], "rotor_inertia": jm}},  # omega h 1.5: kept
        joints[1]: {"series_elasticity": {"stiffness": 10 * k_at[1], "rotor_inertia": jm}},  # clamped
    }
    project(cfg, data, scales)
    assert SPRING_OMEGA_H == 1.9
    assert cfg[joints[0]]["series_elasticity"]["stiffness"] == pytest.approx(k_at[0], rel=1e-12)
    assert cfg[joints[1]]["series_elasticity"]["stiffness"] == pytest.approx(k_at[1], rel=1e-12)


def test_torque_limit_starts_reach_the_peak_torque():
    """The torque-limit fit also starts at the peak nominal torque: a joint whose drive torque (inverse
    dynamics) is far below its PD torque peak (a yaw joint of a 3-joint arm: 0.15 vs 15 Nm, tuning seed
    39) otherwise starts deep in saturation, whatever its true limit, and stays there."""
    s = Scales(1e-3, 10.0, 0.1, 1.0, 15.0, 0.15, 1.0, 2.0, 0.01, 0.002)
    grid = LIBRARY["torque_limit"].params[0].grid(s)
    lo, hi = LIBRARY["torque_limit"].params[0].bounds(s)
    assert max(grid) == pytest.approx(s.tau_peak) and lo <= min(grid) < 0.2
    assert all(lo <= g <= hi for g in grid)
