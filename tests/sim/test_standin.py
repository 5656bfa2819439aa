"""The SEA substep kernel against a numpy integration, and the Daisy stand-in on Warp's CPU device."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from kernels.actuator_sea import sea_substep_kernel, vec10


def _limit(v, peak, stall, vmax):
    lim = np.where(vmax > 0, np.clip(stall * (1 - np.abs(v) / np.where(vmax > 0, vmax, 1)), 0, peak), peak)
    return np.where(peak > 0, lim, 1e30)


def _reference(p, q, qd, ctrl_seq, kp, kd, h):
    """Same model in numpy: the targets written to ctrl each step, kp/kd latched once; the motor in
    p["n"] steps of h / n per physics step, the joint given their mean spring torque."""
    nw, n = q.shape[1:]
    th, om = q[0].copy(), np.zeros((nw, n))
    ring = [ctrl_seq[0].copy() for _ in range(p["L"])]
    K, B, steps = p["K"], p["B"], p["n"]
    D = np.where(K > 0, K * p["b"], kd) + B
    hi = h / steps
    taus = []
    for s in range(len(q)):
        tgt_now = ctrl_seq[s]
        ring = ring[1:] + [tgt_now.copy()]
        tgt = np.take_along_axis(np.stack(ring, -1), (p["L"] - 1 - p["delay"])[None, :, None], -1)[..., 0]
        lo = _limit(qd[s], p["peak"], p["stall"], p["vmax"])
        # K = 0: PD on the motor angle; K > 0: PD on the joint sets an effort target (strategy 4)
        tau_ref = np.clip(kp * (tgt - q[s]) - kd * qd[s], -lo, lo)
        acc = []
        for _ in range(steps):
            tau_s = p["k"] * (th - q[s]) + p["b"] * (om - qd[s])
            tau_out = np.clip(tau_s, -lo, lo)
            acc.append(tau_out)
            lm = _limit(om, p["peak"], p["stall"], p["vmax"])
            u_exp = np.where(
                K > 0, (1 + K) * tau_ref - K * (p["k"] * (th - q[s]) - p["b"] * qd[s]), kp * (tgt - th)
            )
            u = u_exp - D * om
            sat = np.abs(u) > lm
            den = np.where(sat, 1.0, 1 + hi * D / p["J"])
            w = np.where(
                sat,
                om + hi * (np.clip(u, -lm, lm) - tau_out) / p["J"],
                (om + hi * (u_exp - tau_out) / p["J"]) / den,
            )
            f = hi * p["mu"] / p["J"] / den
            om = np.where(np.abs(w) > f, w - np.sign(w) * f, 0.0)
            th = th + hi * om
        taus.append(np.mean(acc, 0))
    return np.stack(taus), th, om


@pytest.mark.parametrize(("servo", "substeps"), [("motor", 1), ("effort_cascade", 1), ("effort_cascade", 4)])
def test_sea_kernel_matches_numpy(servo, substeps):
    """The servo on the motor angle (the stand-in of record) and HEBI's effort cascade, with a back-EMF
    damping on some actuators, in one or several motor steps per physics step."""
    rng = np.random.default_rng(0)
    nw, n, steps, h, L = 3, 5, 40, 0.005, 3
    p = {
        "k": rng.uniform(70, 170, n),
        "b": rng.uniform(0, 0.5, n),
        "J": rng.uniform(0.03, 0.2, n),
        "mu": rng.uniform(0, 1, n),
        "delay": rng.integers(0, L, n),
        "peak": rng.uniform(5, 40, n),
        "vmax": rng.uniform(1, 3, n),
        "L": L,
        "K": rng.uniform(2, 7, n) if servo == "effort_cascade" else np.zeros(n),
        "B": np.where(np.arange(n) % 2 == 1, rng.uniform(5, 20, n), 0.0),
        "n": substeps,
    }
    p["stall"] = 2 * p["peak"]
    p["vmax"][0] = 0.0  # no curve on one actuator
    nu, nq = n + 1, n + 2  # actuator i drives qpos i+2 / dof i+1 (index arrays are exercised)
    act_id, qadr, dof = np.arange(n) + 1, np.arange(n) + 2, np.arange(n) + 1
    kp, kd = rng.uniform(50, 150, (nw, n)), rng.uniform(1, 3, (nw, n))
    q = 0.3 * np.cumsum(rng.normal(0, 0.02, (steps, nw, n)), 0)
    qd = rng.normal(0, 1.0, (steps, nw, n))
    qd[0] = 0.0  # first step is a reset
    ctrl_seq = np.repeat(rng.normal(0, 0.5, (steps // 8, nw, n)), 8, axis=0)
    ref_tau, ref_th, ref_om = _reference(p, q, qd, ctrl_seq, kp, kd, h)

    f = lambda a: wp.array(np.asarray(a, np.float32)[None], dtype=float)  # noqa: E731
    gain = np.zeros((nw, nu, 10), np.float32)
    bias = np.zeros((nw, nu, 10), np.float32)
    gain[:, act_id, 0], bias[:, act_id, 1], bias[:, act_id, 2] = kp, -kp, -kd
    gainprm, biasprm = wp.array(gain, dtype=vec10), wp.array(bias, dtype=vec10)
    z = lambda: wp.zeros((nw, n), dtype=float)  # noqa: E731
    state = [z(), z(), z(), wp.zeros((nw, n, L), dtype=float), wp.zeros((nw, n), dtype=int), z(), z(), z()]
    qpos, qvel = np.zeros((nw, nq), np.float32), np.zeros((nw, nu), np.float32)
    ctrl = wp.zeros((nw, nu), dtype=float)
    warm = wp.array(np.ones((nw, nu), np.float32), dtype=float)
    wp.to_torch(warm)[:] = 0.0
    taus = []
    last = None
    for s in range(steps):
        qpos[:, qadr], qvel[:, dof] = q[s], qd[s]
        if last is None or not np.array_equal(ctrl_seq[s], last):
            c = wp.to_torch(ctrl).numpy().copy()
            c[:, act_id] = ctrl_seq[s]
            wp.to_torch(ctrl)[:] = wp.to_torch(wp.array(c, dtype=float))
            last = ctrl_seq[s]
        wp.launch(
            sea_substep_kernel,
            dim=(nw, n),
            inputs=[
                h,
                substeps,
                wp.array(act_id, dtype=int),
                wp.array(qadr, dtype=int),
                wp.array(dof, dtype=int),
                wp.array(np.ones((1, n), np.int32), dtype=int),
                f(p["k"]),
                f(p["b"]),
                f(p["J"]),
                f(p["mu"]),
                wp.array(p["delay"][None].astype(np.int32), dtype=int),
                f(p["peak"]),
                f(p["stall"]),
                f(p["vmax"]),
                f(np.ones(n)),
                f(np.ones(n)),
                f(p["K"]),
                f(p["B"]),
                wp.array(qpos, dtype=float),
                wp.array(qvel, dtype=float),
                warm,
                ctrl,
                gainprm,
                biasprm,
            ],
            outputs=[*state, ctrl, gainprm, biasprm],
        )
        if s == 0:
            wp.to_torch(warm)[:] = 1.0  # past the reset
        taus.append(wp.to_torch(ctrl).numpy()[:, act_id].copy())
    np.testing.assert_allclose(np.stack(taus), ref_tau, rtol=2e-3, atol=2e-3)
    np.testing.assert_allclose(state[0].numpy(), ref_th, rtol=1e-3, atol=1e-4)
    np.testing.assert_allclose(state[1].numpy(), ref_om, rtol=1e-3, atol=1e-3)
    g, b = gainprm.numpy(), biasprm.numpy()
    assert np.all(g[:, act_id, 0] == 1) and np.all(b[:, act_id] == 0)  # torque mode
    assert np.all(g[:, 0, 0] == 0)  # other actuators untouched
    assert np.abs(np.stack(taus)).max() > 1.0  # the test exercised real torques


@pytest.fixture(scope="module")
def standing():
    """World 0 nominal PD, world 1 the stand-in: 3 s at home, then a 0.3 rad step of L1's base joint."""
    torch = pytest.importorskip("torch")
    from helom.model.scene import SceneConfig
    from helom.sim.batched import BatchedSim, SimConfig
    from helom.sim.standin import StandInConfig, attach_standin

    sim = BatchedSim(SimConfig(nworld=2, scene=SceneConfig(with_object=False)))
    st = attach_standin(sim, StandInConfig(worlds=[1]))
    sim.reset()
    z = []
    for _ in range(150):
        sim.step()
        z.append(sim.t.qpos[:, 2].clone())
    q_stand = sim.t.qpos.clone()
    defl = st.spring_deflection()[1].clone()
    a = sim.name2id(__import__("mujoco").mjtObj.mjOBJ_ACTUATOR, "L1_J1_base")
    qadr = int(sim.mjm.jnt_qposadr[sim.mjm.actuator_trnid[a, 0]])
    q0 = sim.t.qpos[:, qadr].clone()
    sim.t.ctrl[:, a] = q0 + 0.3  # world 1's ctrl held a torque: a new value is a new target
    traj = []
    for _ in range(30):
        sim.step()
        traj.append(sim.t.qpos[:, qadr] - q0)
    return {"z": torch.stack(z), "q": q_stand, "defl": defl, "step": torch.stack(traj).numpy(), "sim": sim}


def test_standin_stands_with_spring_deflection(standing):
    z = standing["z"].numpy()
    assert np.all(z[-25:] > 0.15), f"base fell: {z[-1]}"  # home height ~0.22 m
    assert np.abs(z[-1] - z[-25]).max() < 2e-3  # settled
    q = standing["q"].numpy()
    diff = np.abs(q[1, 7:] - q[0, 7:])
    assert diff.max() > 0.01, diff  # the springs (and motor-side servo) sag measurably more
    defl = np.abs(standing["defl"].numpy())
    assert defl.max() > 0.01 and defl.max() < 0.3, defl  # tau / k_s of a few Nm over ~100 Nm/rad


def test_standin_step_response_is_slower(standing):
    s = standing["step"]  # (steps, world) joint displacement after a 0.3 rad step
    rise = [int(np.argmax(s[:, w] > 0.15)) for w in range(2)]
    assert s[:, 0].max() > 0.15 and s[:, 1].max() > 0.15
    assert rise[1] > rise[0], f"stand-in reaches half the step at {rise[1]} vs nominal {rise[0]} steps"


def test_effort_cascade_parameters_reach_the_kernel(standing):
    """StandInConfig's effort gain, motor damping and servo substeps per joint type, and bad values."""
    from helom.sim.standin import StandIn, StandInConfig

    names = ["L1_J1_base", "L1_J2_shoulder", "L1_J3_elbow"]
    cfg = StandInConfig(
        actuators=names,
        effort_gain={"base": 3.5, "shoulder": 6.7, "elbow": 3.5},
        motor_damping=10.0,
        servo_substeps=4,
    )
    st = StandIn(standing["sim"], cfg)
    np.testing.assert_allclose(st.w_params["effort_gain"].numpy()[0], [3.5, 6.7, 3.5])
    np.testing.assert_allclose(st.w_params["motor_damping"].numpy()[0], [10.0, 10.0, 10.0])
    assert st.servo_substeps == 4
    with pytest.raises(ValueError, match="StandInConfig.effort_gain: must be >= 0"):
        StandIn(standing["sim"], StandInConfig(actuators=names, effort_gain=-1.0))
    with pytest.raises(ValueError, match="StandInConfig.servo_substeps: 0"):
        StandIn(standing["sim"], StandInConfig(actuators=names, servo_substeps=0))
