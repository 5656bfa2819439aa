"""Controller observation o_t^c (HeLoM eq. 1), a privileged (critic) observation, feet in base frame.

All kernels read mujoco_warp Data arrays directly (leading dim nworld) and write into preallocated
buffers; the host-side classes allocate those buffers once and expose `wp.to_torch` views of them.
The base is a free joint: qpos[a:a+3] position, qpos[a+3:a+7] quaternion (w, x, y, z), qvel[d:d+3]
world-frame linear velocity, qvel[d+3:d+6] angular velocity in the base frame.
"""

from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

from kernels.math import free_quat, projected_gravity, quat_rotate_inv

wp.set_module_options({"enable_backward": False})


def controller_obs_size(njoint: int, ncmd: int) -> int:
    """Length of o_t^c: omega (3) + g (3) + q (nj) + qd (nj) + a_{t-1} (nj) + u_cmd (ncmd)."""
    return 6 + 3 * njoint + ncmd


@wp.kernel
def controller_obs(
    # In:
    base_qposadr: int,
    base_dofadr: int,
    joint_qposadr: wp.array[int],
    joint_dofadr: wp.array[int],
    default_joint_pos: wp.array2d[float],
    obs_scale: wp.array[float],
    obs_clip: float,
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # In:
    last_action_in: wp.array2d[float],
    command_in: wp.array2d[float],
    # Out:
    obs_out: wp.array2d[float],
):
    """o_t^c = [omega_t, g_t, q_t - q_default, qd_t, a_{t-1}, u_cmd] * obs_scale, launch (nworld, nobs).

    omega_t is the base angular velocity in the base frame, g_t the unit gravity direction in the
    base frame (from the qpos quaternion), q_default is `default_joint_pos[worldid % nbatch]`.
    With `obs_clip > 0` every scaled element is clipped to [-obs_clip, obs_clip].
    """
    worldid, i = wp.tid()
    nj = joint_qposadr.shape[0]

    val = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if i < 3:
        val = qvel_in[worldid, base_dofadr + 3 + i]
    elif i < 6:
        g = projected_gravity(free_quat(qpos_in, worldid, base_qposadr))
        val = g[i - 3]
    elif i < 6 + nj:
        j = i - 6
        val = qpos_in[worldid, joint_qposadr[j]] - default_joint_pos[worldid % default_joint_pos.shape[0], j]
    elif i < 6 + 2 * nj:
        val = qvel_in[worldid, joint_dofadr[i - 6 - nj]]
    elif i < 6 + 3 * nj:
        val = last_action_in[worldid, i - 6 - 2 * nj]
    else:
        val = command_in[worldid, i - 6 - 3 * nj]

    val = val * obs_scale[i]
    if obs_clip > 0.0:
        val = wp.clamp(val, -obs_clip, obs_clip)
    obs_out[worldid, i] = val


def privileged_obs_size(nfoot: int, nparam: int) -> int:
    """Length of the privileged observation: v_base (3) + height (1) + contacts (nfoot) + params."""
    return 4 + nfoot + nparam


@wp.kernel
def privileged_obs(
    # In:
    base_qposadr: int,
    base_dofadr: int,
    foot_touch_adr: wp.array[int],
    # Data in:
    contact_threshold: float,
    # In:
    priv_scale: wp.array[float],
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    sensordata_in: wp.array2d[float],
    # In:
    params_in: wp.array2d[float],
    # Out:
    priv_out: wp.array2d[float],
):
    """Privileged (critic-only) observation, launch (nworld, npriv). Layout, each element * priv_scale:

    [0:3]                base linear velocity in the base frame (m/s)
    [3]                  base height: world z of the free joint (m; flat ground at z = 0)
    [4:4+nfoot]          foot contact flags, 1.0 where sensordata[foot_touch_adr[i]] > contact_threshold
    [4+nfoot:]           per-world physical parameters `params_in[worldid % nbatch]` copied as given
                         (e.g. the domain-randomization row of kernels.domain_rand, DR_PARAMS layout:
                         friction, com shift xyz, mass scale, inertia scale, kp scale, kd scale)
    """
    worldid, i = wp.tid()
    nfoot = foot_touch_adr.shape[0]

    val = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if i < 3:
        q = free_quat(qpos_in, worldid, base_qposadr)
        v_world = wp.vec3(
            qvel_in[worldid, base_dofadr],
            qvel_in[worldid, base_dofadr + 1],
            qvel_in[worldid, base_dofadr + 2],
        )
        v = quat_rotate_inv(q, v_world)
        val = v[i]
    elif i == 3:
        val = qpos_in[worldid, base_qposadr + 2]
    elif i < 4 + nfoot:
        if sensordata_in[worldid, foot_touch_adr[i - 4]] > contact_threshold:
            val = 1.0
    else:
        val = params_in[worldid % params_in.shape[0], i - 4 - nfoot]
    priv_out[worldid, i] = val * priv_scale[i]


@wp.kernel
def foot_pos_base(
    # In:
    base_bodyid: int,
    foot_siteid: wp.array[int],
    # Data in:
    xpos_in: wp.array2d[wp.vec3],
    xquat_in: wp.array2d[wp.quat],
    site_xpos_in: wp.array2d[wp.vec3],
    # Out:
    foot_pos_out: wp.array2d[wp.vec3],
):
    """Foot site positions relative to the base body origin, in the base frame; launch (nworld, nfoot).

    Uses xpos/xquat (not qpos) so base and sites come from the same kinematics pass.
    """
    worldid, i = wp.tid()
    rel = site_xpos_in[worldid, foot_siteid[i]] - xpos_in[worldid, base_bodyid]
    foot_pos_out[worldid, i] = quat_rotate_inv(xquat_in[worldid, base_bodyid], rel)


# ---------------------------------------------------------------------------------------------
# Host-side helpers: allocate the output buffers once and launch.


def _index_array(owner: str, name: str, values: Sequence[int] | np.ndarray, device) -> wp.array:
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer) or (arr < 0).any():
        raise ValueError(
            f"kernels/observations.py {owner}: {name} must be a non-empty 1-D array of "
            f"non-negative ints, got {arr!r}"
        )
    return wp.array(arr.astype(np.int32), dtype=int, device=device)


def _float_array(owner: str, name: str, values, shape: tuple[int, ...], device) -> wp.array:
    arr = np.asarray(values, dtype=np.float32)
    if arr.shape != shape:
        raise ValueError(f"kernels/observations.py {owner}: {name} must have shape {shape}, got {arr.shape}")
    return wp.array(arr, dtype=float, device=device)


def _check_rows(owner: str, name: str, arr: wp.array, nworld: int, ncol: int | None = None) -> None:
    if arr.shape[0] != nworld or (ncol is not None and (arr.ndim != 2 or arr.shape[1] != ncol)):
        want = f"({nworld}, {ncol})" if ncol is not None else f"({nworld}, ...)"
        raise ValueError(f"kernels/observations.py {owner}: {name} must have shape {want}, got {arr.shape}")


class ControllerObs:
    """Owns the o_t^c buffer `obs` (nworld, nobs) and its torch view `obs_torch`.

    `default_joint_pos` is (nj,) or (nbatch, nj) (per-world defaults, indexed worldid % nbatch);
    `obs_scale` is (nobs,) (default ones); `obs_clip <= 0` disables clipping.
    """

    def __init__(
        self,
        nworld: int,
        *,
        base_qposadr: int,
        base_dofadr: int,
        joint_qposadr: Sequence[int] | np.ndarray,
        joint_dofadr: Sequence[int] | np.ndarray,
        default_joint_pos: np.ndarray,
        ncmd: int,
        obs_scale: np.ndarray | None = None,
        obs_clip: float = 0.0,
        device: wp.DeviceLike = None,
    ) -> None:
        owner = "ControllerObs"
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.base_qposadr = int(base_qposadr)
        self.base_dofadr = int(base_dofadr)
        self.joint_qposadr = _index_array(owner, "joint_qposadr", joint_qposadr, self.device)
        self.joint_dofadr = _index_array(owner, "joint_dofadr", joint_dofadr, self.device)
        self.njoint = self.joint_qposadr.shape[0]
        if self.joint_dofadr.shape[0] != self.njoint:
            raise ValueError(
                f"kernels/observations.py {owner}: joint_dofadr has {self.joint_dofadr.shape[0]} "
                f"entries, joint_qposadr {self.njoint}"
            )
        self.ncmd = int(ncmd)
        self.nobs = controller_obs_size(self.njoint, self.ncmd)
        dq = np.atleast_2d(np.asarray(default_joint_pos, dtype=np.float32))
        self.default_joint_pos = _float_array(
            owner, "default_joint_pos", dq, (dq.shape[0], self.njoint), self.device
        )
        scale = np.ones(self.nobs, np.float32) if obs_scale is None else obs_scale
        self.obs_scale = _float_array(owner, "obs_scale", scale, (self.nobs,), self.device)
        self.obs_clip = float(obs_clip)
        self.obs = wp.zeros((nworld, self.nobs), dtype=float, device=self.device)
        self.obs_torch: torch.Tensor = wp.to_torch(self.obs)

    def compute(self, qpos: wp.array, qvel: wp.array, last_action: wp.array, command: wp.array) -> None:
        """Writes o_t^c from mujoco_warp `qpos`/`qvel`, the previous action and the command."""
        _check_rows("ControllerObs", "last_action", last_action, self.nworld, self.njoint)
        _check_rows("ControllerObs", "command", command, self.nworld, self.ncmd)
        wp.launch(
            controller_obs,
            dim=(self.nworld, self.nobs),
            inputs=[
                self.base_qposadr,
                self.base_dofadr,
                self.joint_qposadr,
                self.joint_dofadr,
                self.default_joint_pos,
                self.obs_scale,
                self.obs_clip,
                qpos,
                qvel,
                last_action,
                command,
            ],
            outputs=[self.obs],
            device=self.device,
        )


class PrivilegedObs:
    """Owns the privileged observation buffer `priv` (nworld, npriv) (layout: see `privileged_obs`)."""

    def __init__(
        self,
        nworld: int,
        *,
        base_qposadr: int,
        base_dofadr: int,
        foot_touch_adr: Sequence[int] | np.ndarray,
        nparam: int,
        contact_threshold: float = 1.0,
        priv_scale: np.ndarray | None = None,
        device: wp.DeviceLike = None,
    ) -> None:
        owner = "PrivilegedObs"
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.base_qposadr = int(base_qposadr)
        self.base_dofadr = int(base_dofadr)
        self.foot_touch_adr = _index_array(owner, "foot_touch_adr", foot_touch_adr, self.device)
        self.nparam = int(nparam)
        self.npriv = privileged_obs_size(self.foot_touch_adr.shape[0], self.nparam)
        scale = np.ones(self.npriv, np.float32) if priv_scale is None else priv_scale
        self.priv_scale = _float_array(owner, "priv_scale", scale, (self.npriv,), self.device)
        self.contact_threshold = float(contact_threshold)
        self.priv = wp.zeros((nworld, self.npriv), dtype=float, device=self.device)
        self.priv_torch: torch.Tensor = wp.to_torch(self.priv)

    def compute(self, qpos: wp.array, qvel: wp.array, sensordata: wp.array, params: wp.array) -> None:
        """Writes the privileged observation; `params` is (nbatch, nparam), nbatch 1 or nworld."""
        if params.ndim != 2 or params.shape[1] != self.nparam:
            raise ValueError(
                f"kernels/observations.py PrivilegedObs: params must have shape (nbatch, "
                f"{self.nparam}), got {params.shape}"
            )
        wp.launch(
            privileged_obs,
            dim=(self.nworld, self.npriv),
            inputs=[
                self.base_qposadr,
                self.base_dofadr,
                self.foot_touch_adr,
                self.contact_threshold,
                self.priv_scale,
                qpos,
                qvel,
                sensordata,
                params,
            ],
            outputs=[self.priv],
            device=self.device,
        )


class FootPosBase:
    """Owns `foot_pos` (nworld, nfoot) wp.vec3 (torch view (nworld, nfoot, 3)): feet in the base frame."""

    def __init__(
        self,
        nworld: int,
        *,
        base_bodyid: int,
        foot_siteid: Sequence[int] | np.ndarray,
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.base_bodyid = int(base_bodyid)
        self.foot_siteid = _index_array("FootPosBase", "foot_siteid", foot_siteid, self.device)
        self.nfoot = self.foot_siteid.shape[0]
        self.foot_pos = wp.zeros((nworld, self.nfoot), dtype=wp.vec3, device=self.device)
        self.foot_pos_torch: torch.Tensor = wp.to_torch(self.foot_pos)

    def compute(self, xpos: wp.array, xquat: wp.array, site_xpos: wp.array) -> None:
        """Writes the foot positions from mujoco_warp `xpos`, `xquat`, `site_xpos`."""
        wp.launch(
            foot_pos_base,
            dim=(self.nworld, self.nfoot),
            inputs=[self.base_bodyid, self.foot_siteid, xpos, xquat, site_xpos],
            outputs=[self.foot_pos],
            device=self.device,
        )
