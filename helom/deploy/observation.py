"""The Controller observation o_t^c from a plain `mujoco.MjData` (or raw qpos/qvel), in numpy.

Computes exactly what `kernels.observations.controller_obs` computes on the GPU, for the layout, scales
and joint order a `Sidecar` documents (see `helom.deploy.sidecar` for the terms). Joint names are
resolved to qpos/dof addresses through the MjModel once, so the same sidecar works with any model
whose joint names match (e.g. one with extra bodies, or a hardware-state adapter's model).
No Warp: this runs on the robot's computer.
"""

from __future__ import annotations

import mujoco
import numpy as np

from helom.deploy.sidecar import Sidecar, SidecarError


def quat_rotate_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates v (3,) by the inverse of the unit (w, x, y, z) quaternion q (world -> body frame)."""
    s, u = q[0], q[1:4]
    return 2.0 * np.dot(u, v) * u + (s * s - np.dot(u, u)) * v - 2.0 * s * np.cross(u, v)


def projected_gravity(q: np.ndarray) -> np.ndarray:
    """Unit gravity direction (0, 0, -1) in the frame of orientation q (w, x, y, z), normalized first."""
    q = np.asarray(q, dtype=np.float64)
    return quat_rotate_inv(q / np.linalg.norm(q), np.array([0.0, 0.0, -1.0]))


class ObservationBuilder:
    """o_t^c for one robot: `build(d, last_action, command)` -> (obs_dim,) float32."""

    def __init__(self, mjm: mujoco.MjModel, sidecar: Sidecar) -> None:
        self.sidecar = sidecar
        obj = mujoco.mjtObj
        base = mujoco.mj_name2id(mjm, obj.mjOBJ_JOINT, sidecar.base_joint)
        if base < 0 or int(mjm.jnt_type[base]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise SidecarError(f"sidecar base_joint {sidecar.base_joint!r}: not a free joint of the model")
        self.base_qposadr = int(mjm.jnt_qposadr[base])
        self.base_dofadr = int(mjm.jnt_dofadr[base])
        jids = []
        for name in sidecar.joint_names:
            j = mujoco.mj_name2id(mjm, obj.mjOBJ_JOINT, name)
            if j < 0:
                raise SidecarError(f"sidecar joint_names: the model has no joint {name!r}")
            if int(mjm.jnt_type[j]) not in (
                int(mujoco.mjtJoint.mjJNT_HINGE),
                int(mujoco.mjtJoint.mjJNT_SLIDE),
            ):
                raise SidecarError(f"sidecar joint_names: {name!r} is not a hinge or slide joint")
            jids.append(j)
        self.joint_qposadr = mjm.jnt_qposadr[jids].astype(np.int64)
        self.joint_dofadr = mjm.jnt_dofadr[jids].astype(np.int64)
        self.default_joint_pos = np.asarray(sidecar.default_joint_pos, dtype=np.float64)
        self.scale = sidecar.obs_scale_vector().astype(np.float64)
        self.obs_clip = float(sidecar.obs_clip)
        self.obs_dim = sidecar.obs_dim
        self.num_joints = sidecar.num_joints
        self.ncmd = len(sidecar.command_layout)
        self.nq, self.nv = mjm.nq, mjm.nv

    def terms(
        self, qpos: np.ndarray, qvel: np.ndarray, last_action: np.ndarray, command: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Unscaled terms by name (float64)."""
        qpos = np.asarray(qpos, dtype=np.float64)
        qvel = np.asarray(qvel, dtype=np.float64)
        last_action = np.asarray(last_action, dtype=np.float64)
        command = np.asarray(command, dtype=np.float64)
        for name, arr, n in (
            ("qpos", qpos, self.nq),
            ("qvel", qvel, self.nv),
            ("last_action", last_action, self.num_joints),
            ("command", command, self.ncmd),
        ):
            if arr.shape != (n,):
                raise ValueError(
                    f"helom/deploy/observation.py: {name} must have shape ({n},), got {arr.shape}"
                )
        a, v = self.base_qposadr, self.base_dofadr
        return {
            "base_ang_vel": qvel[v + 3 : v + 6],
            "projected_gravity": projected_gravity(qpos[a + 3 : a + 7]),
            "joint_pos": qpos[self.joint_qposadr] - self.default_joint_pos,
            "joint_vel": qvel[self.joint_dofadr],
            "last_action": last_action,
            "command": command,
        }

    def build_from_state(
        self, qpos: np.ndarray, qvel: np.ndarray, last_action: np.ndarray, command: np.ndarray
    ) -> np.ndarray:
        """o_t^c from a full qpos (nq,) / qvel (nv,) of the model, in sidecar layout order."""
        terms = self.terms(qpos, qvel, last_action, command)
        obs = np.concatenate([terms[t.name] for t in self.sidecar.observation]) * self.scale
        if self.obs_clip > 0.0:
            obs = np.clip(obs, -self.obs_clip, self.obs_clip)
        return obs.astype(np.float32)

    def build(self, d: mujoco.MjData, last_action: np.ndarray, command: np.ndarray) -> np.ndarray:
        """o_t^c from `d.qpos` / `d.qvel` (no mj_forward needed: only qpos/qvel are read)."""
        return self.build_from_state(d.qpos, d.qvel, last_action, command)
