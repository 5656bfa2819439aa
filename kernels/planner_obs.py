"""Planner observation o_t^p and the Planner's privileged critic observation x_t^p (HeLoM III-A.1).

o_t^p = [p_object (3), R_object (3), p_object^cmd (3), R_object^cmd (3), o_t^c (nobs_c)], 81 for
HeLoM's 69-d o_t^c. Every pose entry is expressed in the robot base frame:

    p_object      = R_b^T (p_o - p_b)                    object body origin (its geometric centre)
    R_object      = R_b^T R_o e_x                        the object's local x axis
    p_object^cmd  = R_b^T ((x*, y*, z_o) - p_b)           target position
    R_object^cmd  = R_b^T (cos yaw*, sin yaw*, 0)         the target frame's x axis

with (p_b, R_b) the base free-joint pose, (p_o, R_o) the object free-joint pose (qpos, as a motion
capture system reports body poses; `helom.deploy.mocap` computes the same from such poses), and the
per-world target (x*, y*, yaw*). The target height is not commanded (the object rests on the
ground), so the target takes the object's current height z_o: p_object^cmd - p_object is then a
horizontal world vector seen from the base.

Orientation encoding (3 dims each, our choice; the paper only says R in R^3): the unit x axis of
the object (target) frame in the base frame. Why not roll/pitch/yaw relative to the base: the
wrapped yaw jumps by 2 pi when the object faces away from the robot, a common state since the robot
approaches from any side and targets span +-180 deg; the axis is continuous everywhere. The
relative yaw is atan2(R[1], R[0]) (the ZYX yaw difference for a level base, and the heading the
success test uses), R[2] is the elevation of the object's x axis (its pitch relative to the base).
Roll about the object's own x axis is not encoded: no 3-d encoding of SO(3) is both continuous and
complete, the object stays within 40 deg of upright (the episode resets beyond), and tipping still
shows in the object height p_object[2].

x_t^p = [dimensions (3), mass (1), com (3), inertia (9), restitution (1), contact (nfoot), friction
(1)], 20 for two front feet: per-world object parameters packed in OBJECT_PARAM_LAYOUT order
(`pack_object_params`) plus front-foot/object contact flags read from mujoco_warp's contact list.
"""

from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

from kernels.geometry import yaw_quat
from kernels.math import free_quat, quat_rotate, quat_rotate_inv

wp.set_module_options({"enable_backward": False})

PLANNER_POSE_OBS = wp.constant(12)
"""Length of the pose part of o_t^p (before o_t^c)."""

OBJECT_PARAM_LAYOUT: tuple[tuple[str, int], ...] = (
    ("dimensions", 3),
    ("mass", 1),
    ("com", 3),
    ("inertia", 9),
    ("restitution", 1),
    ("friction", 1),
)
"""Columns of the packed per-world object parameter array (18): full extents x, y, z (m), mass
(kg), COM in the object body frame (m), inertia about the COM in the body frame as a row-major 3x3
matrix (kg m^2), restitution, sliding friction of the object surface."""
NOBJECT_PARAM = sum(n for _, n in OBJECT_PARAM_LAYOUT)
_FRICTION_COL = wp.constant(NOBJECT_PARAM - 1)

CONTACT_CONSTRAINT = wp.constant(1)
"""mujoco_warp ContactType.CONSTRAINT bit: only physical (solver) contacts count as touching."""
ROLE_NONE = wp.constant(-1)
ROLE_OBJECT = wp.constant(-2)
"""`geom_role` entries: -1 other geom, -2 object geom, i >= 0 foot i."""


def planner_obs_size(ncontroller_obs: int) -> int:
    """Length of o_t^p: 12 pose entries + o_t^c."""
    return PLANNER_POSE_OBS + ncontroller_obs


def planner_priv_size(nfoot: int) -> int:
    """Length of x_t^p: 18 object parameters + nfoot contact flags."""
    return NOBJECT_PARAM + nfoot


@wp.func
def _free_pos(qpos: wp.array2d[float], worldid: int, qposadr: int) -> wp.vec3:
    return wp.vec3(qpos[worldid, qposadr], qpos[worldid, qposadr + 1], qpos[worldid, qposadr + 2])


@wp.func
def planner_pose_entry(
    base_pos: wp.vec3, base_quat: wp.quat, obj_pos: wp.vec3, obj_quat: wp.quat, target: wp.vec3, i: int
) -> float:
    """Entry i (0..11) of the pose part of o_t^p; `target` = (x*, y*, yaw*) in the world."""
    v = wp.vec3(0.0)
    if i < 3:
        v = quat_rotate_inv(base_quat, obj_pos - base_pos)
    elif i < 6:
        v = quat_rotate_inv(base_quat, quat_rotate(obj_quat, wp.vec3(1.0, 0.0, 0.0)))
    elif i < 9:
        v = quat_rotate_inv(base_quat, wp.vec3(target[0], target[1], obj_pos[2]) - base_pos)
    else:
        v = quat_rotate_inv(base_quat, quat_rotate(yaw_quat(target[2]), wp.vec3(1.0, 0.0, 0.0)))
    return v[i % 3]


@wp.kernel
def planner_obs(
    # In:
    base_qposadr: int,
    object_qposadr: int,
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    target_in: wp.array2d[float],
    controller_obs_in: wp.array2d[float],
    # Out:
    obs_out: wp.array2d[float],
):
    """o_t^p (layout: module doc), launch (nworld, 12 + nobs_c); target_in (nworld, 3) = x*, y*, yaw*."""
    worldid, i = wp.tid()
    if i >= PLANNER_POSE_OBS:
        obs_out[worldid, i] = controller_obs_in[worldid, i - PLANNER_POSE_OBS]
        return
    target = wp.vec3(target_in[worldid, 0], target_in[worldid, 1], target_in[worldid, 2])
    obs_out[worldid, i] = planner_pose_entry(
        _free_pos(qpos_in, worldid, base_qposadr),
        free_quat(qpos_in, worldid, base_qposadr),
        _free_pos(qpos_in, worldid, object_qposadr),
        free_quat(qpos_in, worldid, object_qposadr),
        target,
        i,
    )


@wp.kernel
def zero_contact_flags(
    # Out:
    flags_out: wp.array2d[float],
):
    """flags = 0, launch (nworld, nfoot); run before `foot_object_contact`."""
    worldid, i = wp.tid()
    flags_out[worldid, i] = 0.0


@wp.kernel
def foot_object_contact(
    # In:
    geom_role: wp.array[int],
    # Data in:
    contact_dist_max: float,
    nacon_in: wp.array[int],
    contact_geom_in: wp.array[wp.vec2i],
    contact_worldid_in: wp.array[int],
    contact_dist_in: wp.array[float],
    contact_type_in: wp.array[int],
    # Out:
    flags_out: wp.array2d[float],
):
    """flags[w, i] = 1 if a constraint contact of world w pairs foot i with an object geom.

    Launch (naconmax,) over mujoco_warp's contact list (`d.contact.*`, `d.nacon`); entries at or
    beyond nacon (or naconmax on overflow) are stale and skipped. A contact counts when its
    distance <= contact_dist_max (0: touching or penetrating; contacts inside a positive geom margin
    have dist > 0). geom_role (ngeom,): ROLE_OBJECT for object geoms, i >= 0 for foot i's geoms.
    """
    cid = wp.tid()
    if cid >= nacon_in[0]:
        return
    if (contact_type_in[cid] & CONTACT_CONSTRAINT) == 0 or contact_dist_in[cid] > contact_dist_max:
        return
    g = contact_geom_in[cid]
    if g[0] < 0 or g[1] < 0:
        return
    r0 = geom_role[g[0]]
    r1 = geom_role[g[1]]
    foot = int(-1)  # noqa: UP018 (Warp: dynamic, not constant)
    if r0 >= 0 and r1 == ROLE_OBJECT:
        foot = r0
    elif r1 >= 0 and r0 == ROLE_OBJECT:
        foot = r1
    if foot >= 0:
        wp.atomic_max(flags_out, contact_worldid_in[cid], foot, 1.0)


@wp.kernel
def planner_privileged_obs(
    # In:
    object_params_in: wp.array2d[float],
    contact_in: wp.array2d[float],
    # Out:
    priv_out: wp.array2d[float],
):
    """x_t^p, launch (nworld, 18 + nfoot). Layout:

    [0:3] dimensions, [3] mass, [4:7] com, [7:16] inertia (row-major 3x3), [16] restitution,
    [17:17+nfoot] front-foot contact flags, [17+nfoot] friction; parameters from
    object_params_in[worldid % nbatch] (OBJECT_PARAM_LAYOUT), flags from contact_in[worldid].
    """
    worldid, i = wp.tid()
    nfoot = contact_in.shape[1]
    row = worldid % object_params_in.shape[0]
    val = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if i < _FRICTION_COL:
        val = object_params_in[row, i]
    elif i < _FRICTION_COL + nfoot:
        val = contact_in[worldid, i - _FRICTION_COL]
    else:
        val = object_params_in[row, _FRICTION_COL]
    priv_out[worldid, i] = val


# ---------------------------------------------------------------------------------------------
# Host side.


def pack_object_params(
    dimensions: np.ndarray,
    mass: np.ndarray,
    com: np.ndarray,
    inertia: np.ndarray,
    restitution: np.ndarray,
    friction: np.ndarray,
) -> np.ndarray:
    """(n, 18) float32 array in OBJECT_PARAM_LAYOUT order from per-world numpy arrays.

    dimensions (n, 3) full extents, mass (n,), com (n, 3), inertia (n, 3) principal moments in the
    body axes (placed on the diagonal) or (n, 3, 3) full matrices, restitution (n,), friction (n,).
    """
    dims = np.asarray(dimensions, np.float32)
    if dims.ndim != 2 or dims.shape[1] != 3:
        raise ValueError(
            f"kernels/planner_obs.py pack_object_params: dimensions must be (n, 3), got {dims.shape}"
        )
    n = dims.shape[0]
    inertia = np.asarray(inertia, np.float32)
    if inertia.shape == (n, 3):
        inertia = inertia[:, :, None] * np.eye(3, dtype=np.float32)
    parts = {
        "dimensions": (dims, (n, 3)),
        "mass": (np.asarray(mass, np.float32), (n,)),
        "com": (np.asarray(com, np.float32), (n, 3)),
        "inertia": (inertia, (n, 3, 3)),
        "restitution": (np.asarray(restitution, np.float32), (n,)),
        "friction": (np.asarray(friction, np.float32), (n,)),
    }
    for name, (arr, shape) in parts.items():
        if arr.shape != shape:
            want = "(n, 3) or (n, 3, 3)" if name == "inertia" else str(shape)
            raise ValueError(
                f"kernels/planner_obs.py pack_object_params: {name} must be {want} with n={n}, "
                f"got {arr.shape}"
            )
    return np.concatenate([parts[name][0].reshape(n, -1) for name, _ in OBJECT_PARAM_LAYOUT], axis=1)


def _check_shape(owner: str, name: str, arr: wp.array, shape: tuple[int, ...]) -> None:
    if tuple(arr.shape) != shape:
        raise ValueError(f"kernels/planner_obs.py {owner}: {name} must have shape {shape}, got {arr.shape}")


def _geom_ids(owner: str, name: str, values, ngeom: int) -> np.ndarray:
    arr = np.asarray(values)
    if (
        arr.ndim != 1
        or arr.size == 0
        or not np.issubdtype(arr.dtype, np.integer)
        or (arr < 0).any()
        or (arr >= ngeom).any()
    ):
        raise ValueError(
            f"kernels/planner_obs.py {owner}: {name} must be a non-empty 1-D array of geom ids in "
            f"[0, {ngeom}), got {arr!r}"
        )
    return arr.astype(np.int32)


class PlannerObs:
    """Owns o_t^p `obs` (nworld, 12 + nobs_c) and its torch view `obs_torch` (layout: module doc).

    `base_qposadr` / `object_qposadr` are the qpos addresses of the robot base and object free joints.
    """

    def __init__(
        self,
        nworld: int,
        *,
        base_qposadr: int,
        object_qposadr: int,
        ncontroller_obs: int,
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.base_qposadr = int(base_qposadr)
        self.object_qposadr = int(object_qposadr)
        self.ncontroller_obs = int(ncontroller_obs)
        self.nobs = planner_obs_size(self.ncontroller_obs)
        self.obs = wp.zeros((nworld, self.nobs), dtype=float, device=self.device)
        self.obs_torch: torch.Tensor = wp.to_torch(self.obs)

    def compute(self, qpos: wp.array, target: wp.array, controller_obs: wp.array) -> None:
        """Writes o_t^p; `target` (nworld, 3) = world x*, y*, yaw*; `controller_obs` (nworld, nobs_c)."""
        _check_shape("PlannerObs", "target", target, (self.nworld, 3))
        _check_shape("PlannerObs", "controller_obs", controller_obs, (self.nworld, self.ncontroller_obs))
        wp.launch(
            planner_obs,
            dim=(self.nworld, self.nobs),
            inputs=[self.base_qposadr, self.object_qposadr, qpos, target, controller_obs],
            outputs=[self.obs],
            device=self.device,
        )


class PlannerPrivilegedObs:
    """Owns `contact` (nworld, nfoot) float flags and x_t^p `priv` (nworld, 18 + nfoot), torch views.

    `foot_geomid` (nfoot,) are the front-foot geoms (left first, as in u_cmd), `object_geomid` all
    geoms of the object body (box, cylinder, mesh pieces); `ngeom` is the model's geom count.
    """

    def __init__(
        self,
        nworld: int,
        *,
        ngeom: int,
        foot_geomid: Sequence[int] | np.ndarray,
        object_geomid: Sequence[int] | np.ndarray,
        contact_dist_max: float = 0.0,
        device: wp.DeviceLike = None,
    ) -> None:
        owner = "PlannerPrivilegedObs"
        self.device = wp.get_device(device)
        self.nworld = nworld
        feet = _geom_ids(owner, "foot_geomid", foot_geomid, ngeom)
        objs = _geom_ids(owner, "object_geomid", object_geomid, ngeom)
        if len(set(feet)) != feet.size or np.intersect1d(feet, objs).size:
            raise ValueError(
                f"kernels/planner_obs.py {owner}: foot_geomid {feet.tolist()} must be distinct and "
                f"disjoint from object_geomid {objs.tolist()}"
            )
        role = np.full(ngeom, ROLE_NONE, np.int32)
        role[objs] = ROLE_OBJECT
        role[feet] = np.arange(feet.size, dtype=np.int32)
        self.nfoot = feet.size
        self.geom_role = wp.array(role, dtype=int, device=self.device)
        self.contact_dist_max = float(contact_dist_max)
        self.npriv = planner_priv_size(self.nfoot)
        self.contact = wp.zeros((nworld, self.nfoot), dtype=float, device=self.device)
        self.priv = wp.zeros((nworld, self.npriv), dtype=float, device=self.device)
        self.contact_torch: torch.Tensor = wp.to_torch(self.contact)
        self.priv_torch: torch.Tensor = wp.to_torch(self.priv)

    def compute_contact(self, d) -> None:
        """Front-foot/object contact flags from a mujoco_warp Data `d` (its contact list)."""
        c = d.contact
        wp.launch(
            zero_contact_flags, dim=(self.nworld, self.nfoot), outputs=[self.contact], device=self.device
        )
        wp.launch(
            foot_object_contact,
            dim=c.dist.shape[0],
            inputs=[self.geom_role, self.contact_dist_max, d.nacon, c.geom, c.worldid, c.dist, c.type],
            outputs=[self.contact],
            device=self.device,
        )

    def compute(self, d, object_params: wp.array) -> None:
        """Contact flags, then x_t^p; `object_params` (nbatch, 18), nbatch 1 or nworld."""
        if object_params.ndim != 2 or object_params.shape[1] != NOBJECT_PARAM:
            raise ValueError(
                f"kernels/planner_obs.py PlannerPrivilegedObs: object_params must have shape "
                f"(nbatch, {NOBJECT_PARAM}) (see pack_object_params), got {object_params.shape}"
            )
        self.compute_contact(d)
        wp.launch(
            planner_privileged_obs,
            dim=(self.nworld, self.npriv),
            inputs=[object_params, self.contact],
            outputs=[self.priv],
            device=self.device,
        )
