"""Synthetic whole-robot logs: Daisy on a floor (plain MuJoCo), position servos tracking sinusoids on the
12 walking joints, front legs held at home; logged at 50 Hz after each control step.

The truth model is built here with MuJoCo's own API (no workflow code): the nominal Daisy plus the
ground plane `helom.model.scene.build_scene` adds, and optionally hidden effects on the walking
joints: a command delay, a softer servo (kp scaled).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from helom import DAISY_XML
from helom.model.daisy import JOINT_NAMES
from helom.model.scene import GROUND_CONAFFINITY, GROUND_CONTYPE
from helom.sim2real.recording import save_recording

WALKING = [j for j in JOINT_NAMES if j.split("_")[0] in ("L3", "L4", "L5", "L6")]
OTHER = [j for j in JOINT_NAMES if j not in WALKING]
DT = 0.02  # control period; 50 Hz samples
SETTLE = 0.3


def truth_model(delay: float = 0.0, kp_scale: float = 1.0) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(DAISY_XML))
    floor = spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    floor.contype, floor.conaffinity = GROUND_CONTYPE, GROUND_CONAFFINITY
    floor.friction = [1.0, 0.005, 0.0001]
    h = spec.option.timestep
    for a in spec.actuators:
        if a.target not in WALKING:
            continue
        if delay > 0:
            a.delay, a.nsample, a.interp = delay, int(np.ceil(delay / h)) + 3, 1
        g, b = np.array(a.gainprm), np.array(a.biasprm)
        g[0], b[1] = g[0] * kp_scale, b[1] * kp_scale  # position servo: gain kp, bias -kp q
        a.gainprm, a.biasprm = g, b
    return spec.compile()


def make_walk_log(
    out: Path,
    seconds: float = 1.5,
    delay: float = 0.0,
    with_tau: bool = False,
    kp_scale: float = 1.0,
) -> tuple[Path, Path, dict]:
    """Writes whole.npz (base state, other joints, floor) and old.npz (the walking joints only) to
    `out`; with `with_tau`, both log tau = the servo torque on each walking joint at the sample instant
    (under the previous command; mj_forward leaves the state and the delay history alone)."""
    m = truth_model(delay, kp_scale)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    home = d.ctrl.copy()
    sub = int(round(DT / m.opt.timestep))
    jnt = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES}
    # actuators are named after their joints or carry the joint as transmission: map by joint
    a_of = {n: next(a for a in range(m.nu) if m.actuator_trnid[a, 0] == jnt[n]) for n in JOINT_NAMES}
    qa = {n: int(m.jnt_qposadr[jnt[n]]) for n in JOINT_NAMES}
    da = {n: int(m.jnt_dofadr[jnt[n]]) for n in JOINT_NAMES}
    for _ in range(int(round(SETTLE / m.opt.timestep))):
        mujoco.mj_step(m, d)
    n = int(round(seconds / DT))
    keys = ("q_cmd", "q", "qd", "tau", "base_qpos", "base_qvel", "q_other", "qd_other", "q_cmd_other")
    rows = {k: [] for k in keys}
    for k in range(n):
        tk = k * DT
        cmd = home.copy()
        for i, j in enumerate(WALKING):
            leg = int(j[1])
            amp = 0.25 if j.endswith("J2_shoulder") else 0.15
            cmd[a_of[j]] += amp * np.sin(2 * np.pi * 1.5 * tk + 0.9 * leg + 0.4 * i) * min(1.0, tk / 0.2)
        rows["q_cmd"].append([cmd[a_of[j]] for j in WALKING])
        rows["q_cmd_other"].append([cmd[a_of[j]] for j in OTHER])
        rows["q"].append([d.qpos[qa[j]] for j in WALKING])
        rows["qd"].append([d.qvel[da[j]] for j in WALKING])
        if with_tau:
            mujoco.mj_forward(m, d)
        rows["tau"].append([d.qfrc_actuator[da[j]] for j in WALKING])
        rows["q_other"].append([d.qpos[qa[j]] for j in OTHER])
        rows["qd_other"].append([d.qvel[da[j]] for j in OTHER])
        rows["base_qpos"].append(d.qpos[:7].copy())
        rows["base_qvel"].append(d.qvel[:6].copy())
        d.ctrl[:] = cmd
        for _ in range(sub):
            mujoco.mj_step(m, d)
    arr = {k: np.asarray(v, np.float64) for k, v in rows.items()}
    t = DT * np.arange(n)
    tau = {"tau": arr["tau"]} if with_tau else {}
    out = Path(out)
    whole = save_recording(
        out / "whole.npz",
        t,
        arr["q_cmd"],
        arr["q"],
        WALKING,
        DAISY_XML,
        DT,
        extra_meta={"floor": True, "floor_friction": 1.0, "other_joints": OTHER},
        **tau,
        **{k: arr[k] for k in ("qd", "base_qpos", "base_qvel", "q_other", "qd_other", "q_cmd_other")},
    )
    old = save_recording(
        out / "old.npz", t, arr["q_cmd"], arr["q"], WALKING, DAISY_XML, DT, qd=arr["qd"], **tau
    )
    return whole, old, arr
