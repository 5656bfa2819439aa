"""Synthetic "measured" recordings from a truth pendulum with a hidden actuator effect, small enough
for the test suite (the benchmark, helom/sim2real/benchmark.py, draws larger cases of five plant
families; its held-out seeds are never used here).

The truth models are written here, as MJCF text, independently of the workflow's model writer; the
workflow gets only the recordings and the nominal model. Truth parameters are returned to the test
and never passed to the workflow. Effects whose magnitude varies per step (stribeck_friction,
load_friction) are not generated here.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from helom.sim2real.recording import save_recording

MASS, LENGTH, KP, KV, H, CONTROL_DT = 0.5, 0.1, 2.0, 0.05, 0.002, 0.01
INERTIA = MASS * LENGTH**2
TICK = 2 * np.pi / 4096  # 12-bit encoder
NOISE = 4e-4  # rad, sensor noise std


def _xml(effects: dict[str, dict[str, float]]) -> str:
    damping = KV * 0  # joint damping of the nominal model is zero; KV sits in the servo
    joint_extra, act_extra = [], []
    kp, kv = KP, KV
    rotor = ""
    tendon = ""
    target = "pendulum"
    for name, p in effects.items():
        if name == "delay":
            n = int(np.ceil(p["delay"] / H)) + 3
            act_extra.append(f'delay="{p["delay"]}" nsample="{n}" interp="linear"')
        elif name == "coulomb_friction":
            # real dry friction holds: a nearly hard friction constraint (MuJoCo's default creeps)
            joint_extra.append(f'frictionloss="{p["friction"]}" solreffriction="{2 * H} 1"')
            joint_extra.append('solimpfriction="0.999 0.999 0.001"')
        elif name == "viscous_damping":
            damping += p["damping"]
        elif name == "armature":
            joint_extra.append(f'armature="{p["armature"]}"')
        elif name == "torque_limit":
            act_extra.append(f'forcelimited="true" forcerange="{-p["tau_max"]} {p["tau_max"]}"')
        elif name == "gain_scale":
            kp = KP * p["kp_scale"]
        elif name == "servo_damping":
            kv += p["kd"]  # the servo controller's own damping: off with the servo
        elif name in ("series_elasticity", "backlash"):
            jm = p["rotor_inertia"]
            if name == "series_elasticity":
                k, lo, hi = p["stiffness"], 0.0, 0.0
            else:
                mu = jm * INERTIA / (jm + INERTIA)
                k, lo, hi = 0.3**2 * mu / H**2, -p["width"] / 2, p["width"] / 2
            rotor = (
                f'<body name="rotor"><joint name="rotor" type="hinge" axis="0 1 0" armature="{jm}"/>'
                '<inertial pos="0 0 0" mass="1e-6" diaginertia="1e-10 1e-10 1e-10"/></body>'
            )
            tendon = (
                f'<tendon><fixed name="spring" stiffness="{k}" springlength="{lo} {hi}">'
                '<joint joint="pendulum" coef="1"/><joint joint="rotor" coef="-1"/></fixed></tendon>'
            )
            target = "rotor"
    return f"""<mujoco model="generator_pendulum">
  <option timestep="{H}" integrator="implicitfast"/>
  <worldbody>
    <body name="arm">
      <joint name="pendulum" type="hinge" axis="0 1 0" damping="{damping}" {" ".join(joint_extra)}/>
      <body name="mass" pos="0 0 {-LENGTH}">
        <inertial pos="0 0 0" mass="{MASS}" diaginertia="1e-7 1e-7 1e-7"/>
      </body>
    </body>
    {rotor}
  </worldbody>
  {tendon}
  <actuator>
    <position name="servo" joint="{target}" kp="{kp}" kv="{kv}" {" ".join(act_extra)}/>
  </actuator>
</mujoco>
"""


def random_effect(name: str, rng: np.random.Generator) -> dict[str, float]:
    u = rng.uniform
    if name == "delay":
        return {"delay": u(0.012, 0.035)}
    if name == "coulomb_friction":
        return {"friction": u(0.04, 0.08)}
    if name == "viscous_damping":
        return {"damping": u(0.04, 0.1)}
    if name == "backlash":
        return {"width": u(0.04, 0.08), "rotor_inertia": u(0.2, 0.4) * INERTIA}
    if name == "series_elasticity":
        return {"stiffness": u(3.0, 6.0) * KP, "rotor_inertia": u(0.15, 0.35) * INERTIA}
    if name == "torque_limit":
        return {"tau_max": u(0.5, 0.6)}
    if name == "gain_scale":
        return {"kp_scale": u(0.55, 0.7) if rng.random() < 0.5 else u(1.5, 1.8)}
    if name == "armature":
        return {"armature": u(0.6, 1.5) * INERTIA}
    raise KeyError(name)


def excitation(kind: str, rng: np.random.Generator, duration: float) -> np.ndarray:
    t = np.arange(0.0, duration, CONTROL_DT)
    if kind == "chirp":
        f0, f1 = 0.3, 3.0
        phase = 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / duration * t**2)
        return 0.15 + 0.8 * np.sin(phase)
    if kind == "steps":
        levels = rng.uniform(-1.0, 1.0, size=int(duration / 0.5) + 1)
        return levels[(t / 0.5).astype(int)]
    if kind == "holds":
        out, i = np.zeros_like(t), 0
        while i < len(t):
            n = int(rng.uniform(0.1, 0.6) / CONTROL_DT)
            out[i : i + n] = rng.uniform(-1.0, 1.0)
            i += n
        return out
    raise KeyError(kind)


def simulate(xml: str, q_cmd: np.ndarray, servo_on: np.ndarray | None = None) -> np.ndarray:
    """The truth model driven by the command (held for CONTROL_DT), sampled at the command times;
    where servo_on is 0 the servo is unpowered (no force: its gains are zeroed)."""
    m = mujoco.MjModel.from_xml_string(xml)
    gain, bias = m.actuator_gainprm[0].copy(), m.actuator_biasprm[0].copy()
    d = mujoco.MjData(m)
    jq = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "pendulum")]
    d.qpos[jq] = q_cmd[0]
    rid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "rotor")
    if rid >= 0:
        d.qpos[m.jnt_qposadr[rid]] = q_cmd[0]
    if m.actuator_history[0, 0] > 0:
        ns = int(m.actuator_history[0, 0])
        mujoco.mj_initCtrlHistory(m, d, 0, -H * np.arange(ns, 0, -1.0), np.full(ns, q_cmd[0]))
    sub = int(round(CONTROL_DT / H))
    q = np.zeros(len(q_cmd))
    for k in range(len(q_cmd)):
        q[k] = d.qpos[jq]
        d.ctrl[0] = q_cmd[k]
        if servo_on is not None:
            m.actuator_gainprm[0], m.actuator_biasprm[0] = gain * servo_on[k], bias * servo_on[k]
        for _ in range(sub):
            mujoco.mj_step(m, d)
    return q


def measure(q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.round((q + rng.normal(0.0, NOISE, q.shape)) / TICK) * TICK


def make_case(
    out: Path, effects: dict[str, dict[str, float]], seed: int, duration: float = 4.0
) -> tuple[list[Path], list[Path]]:
    """Writes nominal.xml, three training recordings (chirp, steps, random holds) and one held-out
    recording (random holds) to `out`; returns (train, test) paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "nominal.xml").write_text(_xml({}))
    truth = _xml(effects)
    rng = np.random.default_rng(seed)
    paths = []
    for kind in ("chirp", "steps", "holds", "holds"):
        q_cmd = excitation(kind, rng, duration)
        q = measure(simulate(truth, q_cmd), rng)
        t = np.arange(len(q_cmd)) * CONTROL_DT
        p = out / f"{kind}_{len(paths)}.npz"
        save_recording(p, t, q_cmd[:, None], q[:, None], ["pendulum"], "nominal.xml", CONTROL_DT)
        paths.append(p)
    return paths[:3], paths[3:]
