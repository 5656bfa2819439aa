"""The candidate-effect library: each effect's parameters, how it changes a fitting-simulator row
(diffsim.P_* columns), and how it is written into an MJCF (MuJoCo-native fields only).

| effect | parameters | MuJoCo |
|---|---|---|
| delay | delay (s) | actuator `delay`, `nsample`, `interp="linear"` (MuJoCo >= 4.0) |
| coulomb_friction | friction (Nm) | joint `frictionloss` |
| viscous_damping | damping (Nm s/rad) | joint `damping` |
| backlash | width (rad), rotor_inertia (kg m^2) | rotor body + fixed tendon, dead-band spring |
| series_elasticity | stiffness (Nm/rad), rotor_inertia (kg m^2) | rotor body + fixed tendon `stiffness` |
| torque_limit | tau_max (Nm), speed_slope (Nm s/rad) | actuator `forcerange`; joint `damping` |
| gain_mismatch | kp_scale, kd_scale | actuator `gainprm`/`biasprm` |
| armature | armature (kg m^2) | joint `armature` |

torque_limit is the torque-speed curve of a voltage-driven servo (Dynamixel, Feetech): the servo's
PD output saturates at tau_max (full duty), and back-EMF takes speed_slope * qdot off whatever it
delivers, so the available torque falls linearly with speed: tau = clip(PD, +-tau_max) - slope qdot.
Series elasticity and backlash put the servo on a rotor (inertia rotor_inertia, collocated PD, as a
MuJoCo position actuator acts on its own joint) coupled to the link through a spring; backlash is a
dead band of the transmission with a stiff contact spring (diffsim.BACKLASH_OMEGA_H).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from helom.sim2real import diffsim as ds
from helom.sim2real.nominal import ROTOR_SUFFIX, TRANSMISSION_SUFFIX, JointNominal


@dataclass
class Scales:
    """Typical magnitudes of one joint's data, for initial guesses and bounds of the fit."""

    inertia: float  # link inertia about the joint, kg m^2
    kp: float
    kd: float
    tau: float  # typical servo torque (std of the nominal PD torque along the data), Nm
    tau_peak: float  # 99th percentile of |nominal PD torque|
    speed: float  # std of measured joint velocity, rad/s
    speed_peak: float
    control_dt: float
    timestep: float

    @property
    def rotor_min(self) -> float:
        # a position servo on a rotor is integrated explicitly: keep h * sqrt(kp / Jm) below 1
        return max(self.kp * self.timestep**2, 1e-4 * self.inertia)


@dataclass
class Param:
    name: str
    unit: str
    log: bool
    bounds: Callable[[Scales], tuple[float, float]]
    grid: Callable[[Scales], list[float]]
    scale: Callable[[Scales], float] = lambda s: 1.0  # step scale of a linear parameter


# (param name, diffsim column(s), op) ; op: "add" to nominal, "set", or "mul" (scale nominal)
Op = tuple[str, tuple[int, ...], str]


@dataclass
class Effect:
    name: str
    params: list[Param]
    ops: list[Op]
    mode: int = 0  # transmission mode it needs (1 spring, 2 backlash)
    doc: str = ""

    def active_params(self, nom: JointNominal) -> list[Param]:
        if self.name == "gain_mismatch" and nom.kvp + nom.kvv == 0:
            return self.params[:1]
        return self.params


def _g(*xs: float) -> Callable[[Scales], list[float]]:
    return lambda s: list(xs)


LIBRARY: dict[str, Effect] = {
    e.name: e
    for e in [
        Effect(
            "delay",
            [
                Param(
                    "delay",
                    "s",
                    False,
                    lambda s: (0.0, 0.3),
                    lambda s: [0.5 * s.control_dt, 1.5 * s.control_dt, 4.0 * s.control_dt],
                    lambda s: s.control_dt,
                )
            ],
            [("delay", (ds.P_DELAY,), "add")],
            doc="command (actuation) latency; a sensing latency looks the same in a replay",
        ),
        Effect(
            "coulomb_friction",
            [
                Param(
                    "friction",
                    "Nm",
                    True,
                    lambda s: (1e-6 * s.tau, 5 * s.tau),
                    lambda s: [0.03 * s.tau, 0.1 * s.tau, 0.3 * s.tau],
                )
            ],
            [("friction", (ds.P_FRIC,), "add")],
            doc="dry friction (MuJoCo friction loss, a soft constraint with the joint's solreffriction)",
        ),
        Effect(
            "viscous_damping",
            [
                Param(
                    "damping",
                    "Nm s/rad",
                    True,
                    lambda s: (1e-6 * s.tau / s.speed, 100 * s.tau / s.speed),
                    lambda s: [0.03 * s.tau / s.speed, 0.1 * s.tau / s.speed, 0.3 * s.tau / s.speed],
                )
            ],
            [("damping", (ds.P_DAMP,), "add")],
            doc="joint viscous friction",
        ),
        Effect(
            "backlash",
            [
                Param("width", "rad", True, lambda s: (1e-4, 0.3), _g(0.005, 0.02, 0.06)),
                Param(
                    "rotor_inertia",
                    "kg m^2",
                    True,
                    lambda s: (s.rotor_min, 10 * s.inertia),
                    lambda s: [max(0.05 * s.inertia, s.rotor_min), max(0.3 * s.inertia, s.rotor_min)],
                ),
            ],
            [("width", (ds.P_W,), "set"), ("rotor_inertia", (ds.P_JM,), "set")],
            mode=2,
            doc="dead band in the gear train between a rotor (servo side) and the link",
        ),
        Effect(
            "series_elasticity",
            [
                Param(
                    "stiffness",
                    "Nm/rad",
                    True,
                    lambda s: (0.2 * s.kp, 1e4 * s.kp),
                    lambda s: [2 * s.kp, 6 * s.kp, 20 * s.kp],
                ),
                Param(
                    "rotor_inertia",
                    "kg m^2",
                    True,
                    lambda s: (s.rotor_min, 10 * s.inertia),
                    lambda s: [max(0.1 * s.inertia, s.rotor_min), max(0.5 * s.inertia, s.rotor_min)],
                ),
            ],
            [("stiffness", (ds.P_KS,), "set"), ("rotor_inertia", (ds.P_JM,), "set")],
            mode=1,
            doc="spring between the servo's rotor (with its inertia) and the link",
        ),
        Effect(
            "torque_limit",
            [
                Param(
                    "tau_max",
                    "Nm",
                    True,
                    lambda s: (0.05 * s.tau_peak, 3 * s.tau_peak),
                    lambda s: [0.25 * s.tau_peak, 0.5 * s.tau_peak, 0.8 * s.tau_peak],
                ),
                Param(
                    "speed_slope",
                    "Nm s/rad",
                    True,
                    lambda s: (1e-6 * s.tau_peak / s.speed_peak, 10 * s.tau_peak / s.speed_peak),
                    lambda s: [1e-4 * s.tau_peak / s.speed_peak, 0.3 * s.tau_peak / s.speed_peak],
                ),
            ],
            [("tau_max", (ds.P_TAUMAX,), "set"), ("speed_slope", (ds.P_DAMP,), "add")],
            doc="saturation of the servo torque and a linear torque-speed curve (back-EMF)",
        ),
        Effect(
            "gain_mismatch",
            [
                Param("kp_scale", "-", True, lambda s: (0.05, 20.0), _g(0.5, 1.0, 2.0)),
                Param("kd_scale", "-", True, lambda s: (0.02, 50.0), _g(0.5, 1.0, 2.0)),
            ],
            [("kp_scale", (ds.P_KP,), "mul"), ("kd_scale", (ds.P_KVP, ds.P_KVV), "mul")],
            doc="servo kp and kd differ from nominal by these factors",
        ),
        Effect(
            "armature",
            [
                Param(
                    "armature",
                    "kg m^2",
                    True,
                    lambda s: (1e-6 * s.inertia, 10 * s.inertia),
                    lambda s: [0.1 * s.inertia, 0.5 * s.inertia, 2 * s.inertia],
                )
            ],
            [("armature", (ds.P_ARM,), "add")],
            doc="reflected rotor inertia, rigidly on the joint",
        ),
    ]
}
EFFECT_NAMES = tuple(LIBRARY)


FRICTION_IMPEDANCE = 0.999
"""Friction written by coulomb_friction is made nearly hard (solimpfriction d = 0.999, solreffriction
timeconst = 2 timesteps): MuJoCo's default soft friction lets a light joint creep under load, which
is not dry friction. The nominal model's own friction, if any, keeps its settings."""


def friction_solref(timestep: float) -> tuple[float, float]:
    return 2.0 * timestep, 1.0


def nominal_row(nom: JointNominal) -> np.ndarray:
    P = np.zeros(ds.NP)
    P[ds.P_FB], P[ds.P_FD] = nom.fric_b, nom.fric_d
    P[ds.P_KP], P[ds.P_KVP], P[ds.P_KVV] = nom.kp, nom.kvp, nom.kvv
    P[ds.P_TAUMAX] = min(nom.tau_max, ds.NO_LIMIT)
    P[ds.P_DAMP], P[ds.P_FRIC], P[ds.P_DELAY] = nom.damping, nom.frictionloss, nom.delay
    return P


def apply_row(
    P: np.ndarray, effects: dict[str, dict[str, float]], timestep: float = 0.0
) -> tuple[np.ndarray, int]:
    """Row with `effects` ({effect: {param: value}}) applied to nominal row P, and its mode."""
    out = P.copy()
    if "coulomb_friction" in effects and timestep > 0:
        tc = friction_solref(timestep)[0]
        out[ds.P_FB], out[ds.P_FD] = 2.0 / (FRICTION_IMPEDANCE * tc), FRICTION_IMPEDANCE
    mode = 0
    for name, vals in effects.items():
        eff = LIBRARY[name]
        for pname, cols, op in eff.ops:
            if pname not in vals:
                continue
            for c in cols:
                if op == "add":
                    out[c] += vals[pname]
                elif op == "set":
                    out[c] = vals[pname]
                else:
                    out[c] *= vals[pname]
        mode = max(mode, eff.mode)
    if "series_elasticity" in effects:
        mode = 1
        out[ds.P_JM] = effects["series_elasticity"]["rotor_inertia"]
        out[ds.P_KS] = effects["series_elasticity"]["stiffness"]
    return out, mode


def param_gradient(P_nom: np.ndarray, effects: dict[str, dict[str, float]], gP: np.ndarray) -> dict:
    """Chain rule from a row's dL/dP to dL/d(effect parameter)."""
    out: dict[str, dict[str, float]] = {}
    both = "series_elasticity" in effects and "backlash" in effects
    for name, vals in effects.items():
        eff = LIBRARY[name]
        out[name] = {}
        for pname, cols, op in eff.ops:
            if pname not in vals:
                continue
            if both and name == "backlash" and pname == "rotor_inertia":
                out[name][pname] = 0.0  # the spring's rotor is used
                continue
            g = 0.0
            for c in cols:
                g += gP[c] * (P_nom[c] if op == "mul" else 1.0)
            out[name][pname] = g
    return out


def backlash_stiffness(rotor_inertia: float, link_inertia: float, timestep: float) -> float:
    """Contact stiffness of the backlash dead-band spring (see diffsim.BACKLASH_OMEGA_H)."""
    mu = rotor_inertia * link_inertia / (rotor_inertia + link_inertia)
    return ds.BACKLASH_OMEGA_H**2 * mu / timestep**2


def write_effects(
    spec: mujoco.MjSpec,
    model: mujoco.MjModel,
    nom: JointNominal,
    effects: dict[str, dict[str, float]],
) -> list[str]:
    """Apply one joint's effects to `spec` (built from the nominal model `model`); returns notes."""
    notes = []
    h = model.opt.timestep
    joint = spec.joint(nom.name)
    acts = [spec.actuator(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)) for a in (nom.pos_act,)]
    if nom.vel_act >= 0:
        acts.append(spec.actuator(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, nom.vel_act)))
    if any(a is None for a in acts):
        raise ValueError(f"{nom.name}: the servo actuators need names to be updated in the MJCF")
    for name, v in effects.items():
        if name == "delay":
            d = nom.delay + v["delay"]
            if d < 0.5 * h:
                notes.append(f"{nom.name}: delay {d * 1e3:.2f} ms < half a timestep, not written")
                continue
            d = max(d, h)  # MuJoCo's shortest positive delay is one step
            for a in acts:
                a.delay = d
                a.nsample = int(np.ceil(d / h)) + 3
                a.interp = 1  # linear, as in the fitting simulator
        elif name == "coulomb_friction":
            joint.frictionloss = joint.frictionloss + v["friction"]
            joint.solref_friction = list(friction_solref(h))
            d = FRICTION_IMPEDANCE
            joint.solimp_friction = [d, d, 0.001, 0.5, 2.0]
        elif name == "viscous_damping":
            joint.damping = _vec(joint.damping, v["damping"])
        elif name == "armature":
            joint.armature = joint.armature + v["armature"]
        elif name == "torque_limit":
            for a in acts:
                a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
                a.forcerange = [-v["tau_max"], v["tau_max"]]
            joint.damping = _vec(joint.damping, v["speed_slope"])
        elif name == "gain_mismatch":
            kd = v.get("kd_scale", 1.0)
            for a in acts:
                g, b = np.array(a.gainprm), np.array(a.biasprm)
                if b[1] != 0:  # position actuator
                    g[0] *= v["kp_scale"]
                    b[1] *= v["kp_scale"]
                else:
                    g[0] *= kd
                b[2] *= kd
                a.gainprm, a.biasprm = g, b
    if "series_elasticity" in effects or "backlash" in effects:
        se, bl = effects.get("series_elasticity"), effects.get("backlash")
        jm = (se or bl)["rotor_inertia"]
        w = bl["width"] if bl else 0.0
        link_inertia = float(nom.inertia(np.array([0.0]))[0]) + effects.get("armature", {}).get("armature", 0)
        k = se["stiffness"] if se else backlash_stiffness(jm, link_inertia, h)
        _add_rotor(spec, model, nom, acts, jm, k, w)
    return notes


def _vec(x, add: float):
    """Joint damping is a scalar in MuJoCo 4 specs (older: a vector); add to its first entry."""
    if np.ndim(x) == 0:
        return float(x) + add
    a = np.array(x, dtype=float)
    a[0] += add
    return a


def _add_rotor(spec, model, nom: JointNominal, acts, jm: float, k: float, w: float) -> None:
    """A rotor body beside the link, on the same axis, carrying the servo; a fixed tendon
    (link - rotor) with a dead-band spring couples them."""
    bid = int(model.jnt_bodyid[nom.jid])
    parent_id = int(model.body_parentid[bid])
    parent = spec.worldbody if parent_id == 0 else spec.body(model.body(parent_id).name)
    rname = nom.name + ROTOR_SUFFIX
    rotor = parent.add_body(name=rname, pos=model.body_pos[bid].copy(), quat=model.body_quat[bid].copy())
    # the rotor's inertia is its joint's armature; a tiny massless-looking geom keeps the body valid
    rotor.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1e-3, 0, 0], mass=1e-6, contype=0, conaffinity=0, group=5
    )
    jt = model.jnt_type[nom.jid]
    rotor.add_joint(
        name=rname,
        type=mujoco.mjtJoint(jt),
        pos=model.jnt_pos[nom.jid].copy(),
        axis=model.jnt_axis[nom.jid].copy(),
        armature=jm,
    )
    for a in acts:
        a.target = rname
        if getattr(a, "inheritrange", 0) > 0:
            # inheritrange reads the target joint's range, and the rotor has none: make it explicit
            a.inheritrange = 0
            a.ctrlrange = model.actuator_ctrlrange[model.actuator(a.name).id].copy()
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    ten = spec.add_tendon(name=nom.name + TRANSMISSION_SUFFIX)
    ten.wrap_joint(nom.name, 1.0)
    ten.wrap_joint(rname, -1.0)
    ten.stiffness = [k, 0.0, 0.0]
    ten.springlength = [-0.5 * w, 0.5 * w]
