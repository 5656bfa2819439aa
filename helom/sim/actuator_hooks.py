"""What the substep hooks that take Daisy's position servos over in torque mode share.

The hooks (helom/sim/standin.py, helom/sim/actuator_net.py) write a torque into ctrl before every
physics substep (kernels/actuator_torque_mode.py says how ctrl is shared with the task's targets);
this module resolves their actuators, widens the ctrlrange so MuJoCo does not clip the torques, and
installs the hook, refusing a second hook on an actuator that another one already drives.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
import warp as wp

from helom.sim.actuator_config import PerJoint
from helom.sim.batched import BatchedSim

JOINT_TYPES = ("base", "shoulder", "elbow")
"""Daisy's joint types (J1_base, J2_shoulder, J3_elbow); every leg has one of each."""


def joint_type(name: str) -> str:
    for k in JOINT_TYPES:
        if k in name:
            return k
    raise KeyError(f"actuator {name!r} is not a Daisy base/shoulder/elbow joint")


def per_joint(value: PerJoint, names: Sequence[str], what: str) -> np.ndarray:
    """`value` per name, float32; `what` names the config field in errors (e.g. 'StandInConfig.coulomb')."""
    if isinstance(value, dict):
        missing = {joint_type(n) for n in names} - set(value)
        if missing:
            raise ValueError(f"{what}: no value for joint type(s) {sorted(missing)}")
        return np.array([value[joint_type(n)] for n in names], np.float32)
    return np.full(len(names), float(value), np.float32)


def daisy_actuators(mjm: mujoco.MjModel) -> list[str]:
    """The names of the model's actuators on Daisy base/shoulder/elbow joints, in actuator order."""
    out = []
    for a in range(mjm.nu):
        name = mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or ""
        if any(k in name for k in JOINT_TYPES):
            out.append(name)
    if not out:
        raise ValueError("the model has no Daisy base/shoulder/elbow actuators")
    return out


@dataclass
class ServoActuators:
    """Position servos on joints that a hook drives, with their joints' qpos / dof addresses."""

    names: list[str]
    act_id: np.ndarray
    qposadr: np.ndarray
    dofadr: np.ndarray

    @staticmethod
    def resolve(sim: BatchedSim, names: Sequence[str], who: str) -> ServoActuators:
        """Look actuators up by name; `who` prefixes the errors."""
        mjm = sim.mjm
        act = np.array([sim.name2id(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names], dtype=np.int64)
        for a, n in zip(act, names, strict=True):
            if mjm.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or mjm.actuator_biasprm[a, 1] == 0:
                raise ValueError(f"{who}: actuator {n!r} is not a position servo on a joint")
        jnt = mjm.actuator_trnid[act, 0]
        return ServoActuators(list(names), act, mjm.jnt_qposadr[jnt], mjm.jnt_dofadr[jnt])

    def widen_ctrlrange(self, sim: BatchedSim) -> np.ndarray:
        """Stop MuJoCo clipping ctrl of these actuators (it will carry torques); returns the nominal
        ctrlrange (n, 2). ctrlrange is one row for all worlds, so a hook that spares some worlds
        leaves their targets unclipped too (the joint limits still hold)."""
        nominal = sim.mjm.actuator_ctrlrange[self.act_id].copy()
        cr = wp.to_torch(sim.m.actuator_ctrlrange)
        wide = torch.tensor([-1.0e10, 1.0e10], device=cr.device)
        cr[:, torch.as_tensor(self.act_id, device=cr.device)] = wide
        return nominal


def install_substep_hook(sim: BatchedSim, hook: Callable[[], None], actuators: ServoActuators) -> None:
    """Put `hook` first in sim.substep_hooks (so later hooks see its torques) and drop the captured
    graph; refuses actuators that an installed hook already drives (the two would fight over ctrl)."""
    mine = set(actuators.act_id.tolist())
    for other in sim.substep_hooks:
        theirs = getattr(getattr(other, "__self__", None), "actuators", None)
        if isinstance(theirs, ServoActuators):
            both = sorted(mine & set(theirs.act_id.tolist()))
            if both:
                names = [mujoco.mj_id2name(sim.mjm, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in both]
                raise ValueError(f"actuators {names} are already driven by {type(other.__self__).__name__}")
    sim.substep_hooks.insert(0, hook)
    sim.invalidate_graph()
