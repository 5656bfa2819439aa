"""Writes the updated model (MJCF) and the actuator-parameter JSON after effects have been named."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco

from helom.sim2real.effects import LIBRARY, write_effects
from helom.sim2real.nominal import extract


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


def write_actuator_params(
    path: Path, joint_names: list[str], effects: dict[str, dict[str, dict[str, float]]], models: dict
) -> Path:
    """The fitted actuator parameters in a form helom's batched simulator (or a person) can read:
    per joint, per effect, the parameter values and the MuJoCo fields they were written to."""
    where = {
        "delay": "actuator delay/nsample/interp=linear",
        "coulomb_friction": "joint frictionloss (added)",
        "viscous_damping": "joint damping (added)",
        "armature": "joint armature (added)",
        "torque_limit": "actuator forcerange = +-tau_max; joint damping += speed_slope",
        "gain_mismatch": "actuator gainprm/biasprm scaled",
        "series_elasticity": "body/joint <joint>_rotor (armature = rotor_inertia) carrying the servo; "
        "fixed tendon <joint>_transmission, stiffness",
        "backlash": "body/joint <joint>_rotor; tendon <joint>_transmission springlength = +-width/2, "
        "stiff contact spring",
    }
    doc = {
        "format": "helom.sim2real actuator parameters v1",
        "joints": {j: effects.get(j, {}) for j in joint_names},
        "mujoco_fields": {n: where[n] for n in LIBRARY},
        "updated_models": {str(k): str(v) for k, v in models.items()},
    }
    path = Path(path)
    path.write_text(json.dumps(doc, indent=2))
    return path
