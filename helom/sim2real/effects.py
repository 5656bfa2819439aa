"""The candidate-effect library: each effect's parameters and how it changes a fitting-simulator row
(diffsim.P_* columns of one joint). How each is written into an MJCF is in model_writer.py.

| effect | parameters | MuJoCo |
|---|---|---|
| delay | delay (s) | actuator `delay`, `nsample`, `interp="linear"` (MuJoCo >= 4.0) |
| coulomb_friction | friction (Nm) | joint `frictionloss` |
| viscous_damping | damping (Nm s/rad) | joint `damping` |
| armature | armature (kg m^2) | joint `armature` |
| torque_limit | tau_max (Nm) | actuator `forcerange` |
| gain_scale | kp_scale (-) | actuator `gainprm`/`biasprm` (kp) |
| series_elasticity | stiffness (Nm/rad), rotor_inertia (kg m^2) | rotor body + fixed tendon `stiffness` |
| backlash | width (rad), rotor_inertia (kg m^2) | rotor body + fixed tendon, dead-band spring |
| stribeck_friction | static (Nm), velocity (rad/s) | friction loss + static exp(-(qd/velocity)^2), per step |
| load_friction | coefficient (-) | friction loss + coefficient x |servo torque|, per step |
| servo_damping | kd (Nm s/rad) | position actuator `biasprm[2]` (its kv, added) |

The parametrisations do not overlap: viscous damping lives in one place (joint damping; the servo's
kv, the back-EMF damping of a voltage-driven servo, is its nominal value and is not rescaled;
servo_damping, below, is offered only where servo-off data tell it from joint damping), a
torque limit is a saturation only (forcerange of each servo actuator; the BAM benches write the
back-EMF as its own velocity actuator, benches.py, so the limit clips the drive kp e and the
saturated servo keeps the torque-speed line tau_max - kv qdot; any further slope is viscous
damping), the gain scale scales kp only. Stribeck's velocity is bounded well below the data's
speeds, so a Stribeck term cannot pose as constant (Coulomb) friction; load-dependent friction is
bounded (LOAD_FRICTION_MAX) so that it cannot pose as a gain scale.

servo_damping is the damping of the servo's own controller (a firmware D term, u = kp e - kd qdot
inside the duty cycle): it acts only while the servo is on (servo_on 1; the replay and the fitting
simulator zero the servo with the torque off) and saturates with the drive, while viscous_damping is
the joint's and brakes a torque-off free swing too. With the servo on throughout, the two differ only
under saturation: servo damping is then viscous damping by another name, which the library must not
hold twice. So servo_damping is a candidate only when the training recordings hold servo-off samples
(SERVO_OFF_MIN, `offered`): there the free swing tells the two apart.

stribeck_friction and load_friction are BAM's friction models (Rhoban, "Better Actuator Models"):
with coulomb_friction and viscous_damping they make BAM's M1 (Coulomb + viscous), M2 (+ Stribeck),
M3 (+ load-dependent) and M4 (both). MuJoCo's friction loss is a constant, so their magnitude is
updated before every physics step from the joint's velocity and the previous step's servo torque
(replay.py; the updated MJCF carries the parameters as a custom numeric, model_writer.py).

Series elasticity and backlash put the servo on a rotor (inertia rotor_inertia, collocated PD, as a
MuJoCo position actuator acts on its own joint) coupled to the link through a spring; backlash is a
dead band of the transmission with a stiff contact spring (diffsim.BACKLASH_OMEGA_H).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from helom.sim2real import diffsim as ds
from helom.sim2real.nominal import JointNominal


@dataclass
class Scales:
    """Typical magnitudes of one joint's data, for initial guesses and bounds of the fit."""

    inertia: float  # joint-space inertia (M[dof, dof] along the data), kg m^2
    kp: float
    kd: float
    tau: float  # typical servo torque (std of the nominal PD torque along the data), Nm
    tau_peak: float  # 99th percentile of |nominal PD torque|
    tau_drive: float  # 99th percentile of |drive torque| by inverse dynamics (<= tau_peak)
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
    per_joint_starts: bool = False
    """Also start each joint at each grid value on its own (fit.coordinate_starts): for a parameter
    whose gradient vanishes where it does not act (a torque limit above every torque the joint
    needs), so that the joint-shared grid index cannot leave one joint stuck at a non-binding start."""


# (param name, diffsim column(s), op) ; op: "add" to nominal, "set", or "mul" (scale nominal)
Op = tuple[str, tuple[int, ...], str]


@dataclass
class Effect:
    name: str
    params: list[Param]
    ops: list[Op]
    mode: int = 0  # transmission mode it needs (1 spring, 2 backlash)
    doc: str = ""
    needs_servo_off: bool = False  # a candidate only with servo-off training samples (`offered`)


def _damping_param(name: str) -> Param:
    """A viscous coefficient (Nm s/rad) scaled by the servo's torque over its speed: joint damping
    (viscous_damping) and the servo loop's kd (servo_damping) share bounds and grid."""
    return Param(
        name,
        "Nm s/rad",
        True,
        lambda s: (1e-6 * s.tau / s.speed, 100 * s.tau / s.speed),
        lambda s: [0.03 * s.tau / s.speed, 0.1 * s.tau / s.speed, 0.3 * s.tau / s.speed],
    )


def _g(*xs: float) -> Callable[[Scales], list[float]]:
    return lambda s: list(xs)


LOAD_FRICTION_MAX = 0.3
"""Load-dependent friction takes at most 30 % of the servo torque: a larger coefficient turns it into
a gain scale (friction k |tau| against the motion of a driven joint leaves (1 - k) tau), which it must
not imitate (on the XL330 benches it took k = 0.7 in place of the kp scale of 0.4)."""


def _rotor(lo: float, hi: float) -> Param:
    return Param(
        "rotor_inertia",
        "kg m^2",
        True,
        lambda s: (s.rotor_min, 10 * s.inertia),
        lambda s: [max(lo * s.inertia, s.rotor_min), max(hi * s.inertia, s.rotor_min)],
    )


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
            [_damping_param("damping")],
            [("damping", (ds.P_DAMP,), "add")],
            doc="joint viscous friction (the only viscous term of the library)",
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
        Effect(
            "torque_limit",
            [
                Param(
                    "tau_max",
                    "Nm",
                    True,
                    lambda s: (0.05 * s.tau_drive, 3 * s.tau_peak),
                    lambda s: [0.6 * s.tau_drive, 0.9 * s.tau_drive, 1.3 * s.tau_drive, s.tau_peak],
                    per_joint_starts=True,
                )
            ],
            [("tau_max", (ds.P_TAUMAX,), "set")],
            doc="saturation of the servo torque (a voltage-driven servo at full duty)",
        ),
        Effect(
            "gain_scale",
            [Param("kp_scale", "-", True, lambda s: (0.05, 20.0), _g(0.5, 1.0, 2.0))],
            [("kp_scale", (ds.P_KP,), "mul")],
            doc="servo stiffness (torque constant x firmware gain) differs from nominal by this factor",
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
                _rotor(0.1, 0.5),
            ],
            [("stiffness", (ds.P_KS,), "set"), ("rotor_inertia", (ds.P_JM,), "set")],
            mode=1,
            doc="spring between the servo's rotor (with its inertia) and the link",
        ),
        Effect(
            "backlash",
            [Param("width", "rad", True, lambda s: (1e-4, 0.3), _g(0.005, 0.02, 0.06)), _rotor(0.05, 0.3)],
            [("width", (ds.P_W,), "set"), ("rotor_inertia", (ds.P_JM,), "set")],
            mode=2,
            doc="dead band in the gear train between a rotor (servo side) and the link",
        ),
        Effect(
            "stribeck_friction",
            [
                Param(
                    "static",
                    "Nm",
                    True,
                    lambda s: (1e-6 * s.tau, 5 * s.tau),
                    lambda s: [0.05 * s.tau, 0.2 * s.tau],
                ),
                Param(
                    "velocity",
                    "rad/s",
                    True,
                    lambda s: (0.005 * s.speed, 0.5 * s.speed),
                    lambda s: [0.05 * s.speed, 0.2 * s.speed],
                ),
            ],
            [("static", (ds.P_FS,), "add"), ("velocity", (ds.P_VS,), "set")],
            doc="extra friction at low speed: static exp(-(qd / velocity)^2) (BAM M2)",
        ),
        Effect(
            "load_friction",
            [Param("coefficient", "-", True, lambda s: (1e-5, LOAD_FRICTION_MAX), _g(0.02, 0.06, 0.15))],
            [("coefficient", (ds.P_KL,), "add")],
            doc="gearbox friction proportional to the transmitted servo torque (BAM M3)",
        ),
        Effect(
            "servo_damping",
            [_damping_param("kd")],
            [("kd", (ds.P_KVP,), "add")],
            doc="damping of the servo's controller (firmware D term): on with the servo only, "
            "saturating with its drive; a candidate only with servo-off training data",
            needs_servo_off=True,
        ),
    ]
}
EFFECT_NAMES = tuple(LIBRARY)
FRICTION_EFFECTS = ("coulomb_friction", "stribeck_friction", "load_friction")

SERVO_OFF_MIN = 0.05
"""Least share of servo-off training samples (servo_on 0, per recorded joint) for servo_damping to be a
candidate. Without a torque-off motion the data cannot tell servo damping from joint damping
(viscous_damping, the library's one viscous term): both brake the same motion with the same force
except where the drive saturates."""


def servo_off_share(recs) -> float:
    """Share of the recordings' samples with the servo off, for the joint with the fewest (0 for
    recordings without a servo_on signal)."""
    n = sum(len(r.t) for r in recs)
    if n == 0:
        return 0.0
    off = sum((r.servo_on == 0).sum(axis=0) for r in recs if r.servo_on is not None)
    return float(np.min(off) / n) if np.ndim(off) else 0.0


def offered(names, recs) -> tuple[list[str], dict[str, str]]:
    """The effects of `names` that are candidates on training recordings `recs`, and why each other
    one is not ({effect: reason}): servo_damping needs SERVO_OFF_MIN of servo-off samples."""
    share = servo_off_share(recs)
    out, why = [], {}
    for n in names:
        if LIBRARY[n].needs_servo_off and share < SERVO_OFF_MIN:
            why[n] = (
                f"servo-off share of the training data {100 * share:.1f} % < {100 * SERVO_OFF_MIN:g} %: "
                "indistinguishable from viscous_damping"
            )
        else:
            out.append(n)
    return out, why


FRICTION_IMPEDANCE = 0.999
"""Friction written by a friction effect is made nearly hard (solimpfriction d = 0.999,
solreffriction timeconst = 2 timesteps): MuJoCo's default soft friction lets a light joint creep
under load, which is not dry friction. The nominal model's own friction, if any, keeps its settings."""


def friction_solref(timestep: float) -> tuple[float, float]:
    return 2.0 * timestep, 1.0


def nominal_row(nom: JointNominal) -> np.ndarray:
    """The fitting-simulator parameters of a joint of the nominal model."""
    P = padding_row()
    P[ds.P_FB], P[ds.P_FD] = nom.fric_b, nom.fric_d
    P[ds.P_KP], P[ds.P_KVP], P[ds.P_KVV] = nom.kp, nom.kvp, nom.kvv
    P[ds.P_TAUMAX] = min(nom.tau_max, ds.NO_LIMIT)
    P[ds.P_DAMP], P[ds.P_FRIC], P[ds.P_DELAY] = nom.damping, nom.frictionloss, nom.delay
    P[ds.P_ARM] = nom.armature
    P[ds.P_CLO], P[ds.P_CHI] = max(nom.ctrl_lo, -ds.NO_LIMIT), min(nom.ctrl_hi, ds.NO_LIMIT)
    P[ds.P_STIFF], P[ds.P_SPREF] = nom.stiffness, nom.springref
    return P


def padding_row() -> np.ndarray:
    """Parameters of a padded (absent) chain joint: no servo, no friction, a valid impedance."""
    P = np.zeros(ds.NP)
    P[ds.P_FD], P[ds.P_VS] = 1.0, 1.0
    P[ds.P_CLO], P[ds.P_CHI] = -ds.NO_LIMIT, ds.NO_LIMIT
    return P


def row_mode(effects: dict[str, dict[str, float]]) -> int:
    """Transmission mode of a joint with these effects: 1 with series elasticity (a backlash dead
    band then sits in the same spring), 2 with backlash alone, else 0."""
    if "series_elasticity" in effects:
        return 1
    return 2 if "backlash" in effects else 0


def apply_row(P: np.ndarray, effects: dict[str, dict[str, float]], timestep: float) -> np.ndarray:
    """Row with `effects` ({effect: {param: value}}) applied to the nominal row P."""
    out = P.copy()
    if any(e in effects for e in FRICTION_EFFECTS):
        tc = friction_solref(timestep)[0]
        out[ds.P_FB], out[ds.P_FD] = 2.0 / (FRICTION_IMPEDANCE * tc), FRICTION_IMPEDANCE
    for name, vals in effects.items():
        for pname, cols, op in LIBRARY[name].ops:
            if pname not in vals:
                continue
            for c in cols:
                if op == "add":
                    out[c] += vals[pname]
                elif op == "set":
                    out[c] = vals[pname]
                else:
                    out[c] *= vals[pname]
    if "series_elasticity" in effects:
        out[ds.P_JM] = effects["series_elasticity"]["rotor_inertia"]
        out[ds.P_KS] = effects["series_elasticity"]["stiffness"]
    return out


def gradient_map(effects: dict[str, dict[str, float]]) -> list[tuple[str, str, list[tuple[int, bool]]]]:
    """[(effect, param, [(column, scales nominal)])]: the columns whose gradient is the parameter's
    (times the nominal value for a scale). With both a spring and backlash, the spring's rotor is used."""
    both = "series_elasticity" in effects and "backlash" in effects
    out = []
    for name, vals in effects.items():
        for pname, cols, op in LIBRARY[name].ops:
            if pname not in vals:
                continue
            if both and name == "backlash" and pname == "rotor_inertia":
                out.append((name, pname, []))
                continue
            out.append((name, pname, [(c, op == "mul") for c in cols]))
    return out


def backlash_stiffness(rotor_inertia: float, link_inertia: float, timestep: float) -> float:
    """Contact stiffness of the backlash dead-band spring (see diffsim.BACKLASH_OMEGA_H)."""
    mu = rotor_inertia * link_inertia / (rotor_inertia + link_inertia)
    return ds.BACKLASH_OMEGA_H**2 * mu / timestep**2
