"""Writes the updated model (MJCF) and the actuator-parameter JSON after effects have been named.

Every effect is written as MuJoCo fields (effects.py has the table), except the speed- and
load-dependent part of the friction loss (stribeck_friction, load_friction): MuJoCo's friction loss
is a constant, so the updated MJCF carries their parameters as a custom numeric
`sim2real_friction:<joint>` = [static, velocity, coefficient], and the replay (replay.py) sets the
joint's frictionloss before every physics step to
    frictionloss_written + static exp(-(qd / velocity)^2) + coefficient |servo torque of the last step|.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np

from helom.sim2real.effects import (
    FRICTION_EFFECTS,
    FRICTION_IMPEDANCE,
    LIBRARY,
    backlash_stiffness,
    friction_solref,
)
from helom.sim2real.nominal import ROTOR_SUFFIX, TRANSMISSION_SUFFIX, JointNominal, extract

DYNAMIC_FRICTION_PREFIX = "sim2real_friction:"
"""Custom numeric of a joint whose friction loss varies with speed and load: [static, velocity,
coefficient] (velocity > 0)."""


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
    if any(e in effects for e in FRICTION_EFFECTS):
        joint.solref_friction = list(friction_solref(h))
        d = FRICTION_IMPEDANCE
        joint.solimp_friction = [d, d, 0.001, 0.5, 2.0]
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
        elif name == "viscous_damping":
            joint.damping = _vec(joint.damping, v["damping"])
        elif name == "armature":
            joint.armature = joint.armature + v["armature"]
        elif name == "torque_limit":
            for a in acts:
                a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
                a.forcerange = [-v["tau_max"], v["tau_max"]]
        elif name == "gain_scale":
            a = acts[0]  # the position actuator: gain kp, bias -kp q
            g, b = np.array(a.gainprm), np.array(a.biasprm)
            g[0] *= v["kp_scale"]
            b[1] *= v["kp_scale"]
            a.gainprm, a.biasprm = g, b
        elif name == "servo_damping":
            a = acts[0]  # the position actuator's kv (bias -kv qdot): zeroed with the servo, clipped with it
            b = np.array(a.biasprm)
            b[2] -= v["kd"]
            a.biasprm = b
    st, lf = effects.get("stribeck_friction"), effects.get("load_friction")
    if st or lf:
        data = [st["static"] if st else 0.0, st["velocity"] if st else 1.0, lf["coefficient"] if lf else 0.0]
        spec.add_numeric(name=DYNAMIC_FRICTION_PREFIX + nom.name, data=data, size=3)
    if "series_elasticity" in effects or "backlash" in effects:
        se, bl = effects.get("series_elasticity"), effects.get("backlash")
        jm = (se or bl)["rotor_inertia"]
        w = bl["width"] if bl else 0.0
        link_inertia = nom.inertia0 + effects.get("armature", {}).get("armature", 0.0)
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
    # the rotor's inertia is its joint's armature; the body itself is as light as MuJoCo allows, its
    # centre of mass on the axis, so the rotor adds nothing to the chain the fitting simulator sees
    rotor.explicitinertial = True
    # (an inertial at the exact body origin is dropped by MjSpec.to_xml: offset it by 1e-9 m)
    rotor.mass, rotor.inertia = 1e-13, [1e-13] * 3
    rotor.ipos = model.jnt_pos[nom.jid].copy() + 1e-9
    jt = model.jnt_type[nom.jid]
    rotor.add_joint(
        name=rname,
        type=mujoco.mjtJoint(jt),
        pos=model.jnt_pos[nom.jid].copy(),
        axis=model.jnt_axis[nom.jid].copy(),
        armature=jm,
        damping=0.0,  # not the defaults class's (Daisy's joints carry damping 0.1)
        frictionloss=0.0,
        stiffness=0.0,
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


def updated_spec(
    nominal_path: Path, joint_names: list[str], effects: dict[str, dict[str, dict[str, float]]]
) -> tuple[mujoco.MjSpec, list[str]]:
    """MjSpec of the nominal model with `effects` ({joint: {effect: {param: value}}}) applied."""
    model = mujoco.MjModel.from_xml_path(str(nominal_path))
    spec = mujoco.MjSpec.from_file(str(nominal_path))
    base = Path(nominal_path).resolve().parent
    # the file is written elsewhere: keep asset folders pointing at the nominal model's
    for attr in ("meshdir", "texturedir"):
        val = getattr(spec, attr, "") or ""
        setattr(spec, attr, str((base / val).resolve()))
    nom = {j.name: j for j in extract(model, joint_names).joints}
    notes = []
    for jname, eff in effects.items():
        notes += write_effects(spec, model, nom[jname], eff)
    return spec, notes


def write_updated_model(
    nominal_path: Path,
    joint_names: list[str],
    effects: dict[str, dict[str, dict[str, float]]],
    out_path: Path,
) -> tuple[Path, list[str]]:
    """Write the updated MJCF; it is loaded back once to check MuJoCo accepts it."""
    spec, notes = updated_spec(nominal_path, joint_names, effects)
    spec.compile()
    xml = spec.to_xml()
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(xml)
    mujoco.MjModel.from_xml_path(str(out_path))
    return out_path, notes


def updated_model(
    nominal_path: Path, joint_names: list[str], effects: dict[str, dict[str, dict[str, float]]]
) -> mujoco.MjModel:
    """The updated model in memory (for replays of candidates without writing files)."""
    spec, _ = updated_spec(nominal_path, joint_names, effects)
    return spec.compile()


MUJOCO_FIELDS = {
    "delay": "actuator delay/nsample/interp=linear",
    "coulomb_friction": "joint frictionloss (added)",
    "viscous_damping": "joint damping (added)",
    "armature": "joint armature (added)",
    "torque_limit": "actuator forcerange = +-tau_max",
    "gain_scale": "position actuator gainprm[0] and biasprm[1] scaled",
    "series_elasticity": "body/joint <joint>_rotor (armature = rotor_inertia) carrying the servo; "
    "fixed tendon <joint>_transmission, stiffness",
    "backlash": "body/joint <joint>_rotor; tendon <joint>_transmission springlength = +-width/2, "
    "stiff contact spring",
    "stribeck_friction": f"custom numeric {DYNAMIC_FRICTION_PREFIX}<joint>[0:2]; the replay adds "
    "static exp(-(qd/velocity)^2) to frictionloss before each step",
    "servo_damping": "position actuator biasprm[2] (its kv) decreased by kd: off with the servo",
    "load_friction": f"custom numeric {DYNAMIC_FRICTION_PREFIX}<joint>[2]; the replay adds "
    "coefficient |servo torque| to frictionloss before each step",
}


def write_actuator_params(
    path: Path, joint_names: list[str], effects: dict[str, dict[str, dict[str, float]]], models: dict
) -> Path:
    """The fitted actuator parameters in a form helom's batched simulator (or a person) can read:
    per joint, per effect, the parameter values and the MuJoCo fields they were written to."""
    doc = {
        "format": "helom.sim2real actuator parameters v2",
        "joints": {j: effects.get(j, {}) for j in joint_names},
        "mujoco_fields": {n: MUJOCO_FIELDS[n] for n in LIBRARY},
        "updated_models": {str(k): str(v) for k, v in models.items()},
    }
    path = Path(path)
    path.write_text(json.dumps(doc, indent=2))
    return path
