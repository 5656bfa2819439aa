"""Per-world model arrays for the one-object-per-world scene (box and cylinder geom on one body).

mujoco_warp reads a model field whose leading dim is nworld per world (`worldid % arr.shape[0]`),
but it cannot change a geom's type per world. The scene therefore gives the object body a box geom
and a cylinder geom; in each world the unused one is shrunk to a speck of `unused_size` at the body
centre, deep inside the used one, where nothing can touch it.

`object_batch_arrays` returns full-size numpy arrays (the model's values tiled over the worlds, the
object's entries overwritten), named and laid out like the mujoco_warp `Model` fields:

    name               shape                   dtype    per-world entries written
    geom_size          (nworld, ngeom, 3)      float32  box: half extents; cylinder: (r, h/2, 0)
    geom_rbound        (nworld, ngeom)         float32  bounding-sphere radius of both object geoms
    geom_aabb          (nworld, ngeom, 2, 3)   float32  [center, half size] in the geom frame
    geom_friction      (nworld, ngeom, 3)      float32  [:, g, 0] = object (and ground) sliding friction
    body_mass          (nworld, nbody)         float32  object mass
    body_inertia       (nworld, nbody, 3)      float32  principal inertia about the COM
    body_ipos          (nworld, nbody, 3)      float32  COM offset in the body frame
    body_iquat         (nworld, nbody, 4)      float32  (1, 0, 0, 0): inertia axes = body axes
    body_subtreemass   (nworld, nbody)         float32  object body and all its ancestors
    body_invweight0    (nworld, nbody, 2)      float32  only if the object is a free root body
    dof_invweight0     (nworld, nv)            float32  only if the object is a free root body

Torsional / rolling friction ([..., 1:]) keep the model's values. Note MuJoCo combines the friction
of two geoms in contact by the element-wise max (unless `priority` differs), so the object-ground
contact uses max(object friction, ground friction).

`apply_object_batch(m, arrays)` writes them into a mujoco_warp Model; do it before the first step
(mujoco_warp specializes some kernels on whether a field is batched). The derived fields
(rbound, aabb, subtreemass, invweight0) are computed here in closed form so that no `set_const`
call is needed; `tests/objects` checks them against `mujoco.mj_setConst`.

For plain MuJoCo (copying one world's row into an MjModel) two compile-time facts matter: the object
body must be compiled with `simple="false"` (MjsBody.simple = False), since a COM offset breaks
MuJoCo's "inertia frame = body frame" shortcut, and the nominal geom sizes should be the largest
sampled ones, since plain MuJoCo's broadphase uses the body bounding volumes of the compiled sizes.
"""

from __future__ import annotations

import mujoco
import numpy as np

from helom.objects.params import BOX, CYLINDER, ObjectParams


class ObjectSceneError(ValueError):
    """The model does not have the object body / geoms the batch expects."""


def _check_ids(
    mjm: mujoco.MjModel, body_id: int, box_geom_id: int, cylinder_geom_id: int, ground: int | None
):
    if not 0 < body_id < mjm.nbody:
        raise ObjectSceneError(
            f"object_batch_arrays: body_id {body_id} is not a body of the model (nbody={mjm.nbody})"
        )
    for name, gid, gtype in (
        ("box_geom_id", box_geom_id, mujoco.mjtGeom.mjGEOM_BOX),
        ("cylinder_geom_id", cylinder_geom_id, mujoco.mjtGeom.mjGEOM_CYLINDER),
    ):
        if not 0 <= gid < mjm.ngeom:
            raise ObjectSceneError(f"object_batch_arrays: {name} {gid} is not a geom of the model")
        if mjm.geom_type[gid] != gtype:
            raise ObjectSceneError(
                f"object_batch_arrays: {name} {gid} has type {mjm.geom_type[gid]}, expected {gtype}"
            )
        if mjm.geom_bodyid[gid] != body_id:
            raise ObjectSceneError(f"object_batch_arrays: {name} {gid} is not on body {body_id}")
        if np.any(mjm.geom_pos[gid] != 0) or np.any(mjm.geom_quat[gid] != [1, 0, 0, 0]):
            raise ObjectSceneError(
                f"object_batch_arrays: {name} {gid} must sit at the body origin, unrotated"
            )
    if ground is not None and not 0 <= ground < mjm.ngeom:
        raise ObjectSceneError(f"object_batch_arrays: ground_geom_id {ground} is not a geom of the model")


def _tile(a: np.ndarray, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(a, dtype=np.float32), (n, *np.shape(a))).copy()


def _free_root_dof(mjm: mujoco.MjModel, body_id: int) -> int | None:
    """First dof of the object's free joint if the body is a free-floating child of the world."""
    if mjm.body_parentid[body_id] != 0 or mjm.body_jntnum[body_id] != 1:
        return None
    j = mjm.body_jntadr[body_id]
    if mjm.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
        return None
    return int(mjm.jnt_dofadr[j])


def _skew(c: np.ndarray) -> np.ndarray:
    z = np.zeros(c.shape[0])
    return np.stack(
        [
            np.stack([z, -c[:, 2], c[:, 1]], -1),
            np.stack([c[:, 2], z, -c[:, 0]], -1),
            np.stack([-c[:, 1], c[:, 0], z], -1),
        ],
        -2,
    )


def object_batch_arrays(
    params: ObjectParams,
    mjm: mujoco.MjModel,
    body_id: int,
    box_geom_id: int,
    cylinder_geom_id: int,
    ground_geom_id: int | None = None,
    unused_size: float = 1e-3,
    friction_average: bool = False,
) -> dict[str, np.ndarray]:
    """Per-world model arrays for `params` (see the module docstring for the exact layout).

    friction_average: the object geoms get (friction + ground_friction) / 2, the contact's coefficient
    under PhysX's rule (PlannerEnvConfig.friction_combine = "average", which also raises their priority)."""
    _check_ids(mjm, body_id, box_geom_id, cylinder_geom_id, ground_geom_id)
    n = params.nworld
    is_cyl = params.type == CYLINDER
    if not np.all((params.type == BOX) | is_cyl):
        raise ObjectSceneError("object_batch_arrays: params.type must hold only BOX (0) or CYLINDER (1)")
    half = 0.5 * np.asarray(params.size, dtype=np.float64)
    r, hh = half[:, 1], half[:, 2]
    u = float(unused_size)

    geom_size = _tile(mjm.geom_size, n)
    geom_size[:, box_geom_id] = np.where(is_cyl[:, None], u, half)
    geom_size[:, cylinder_geom_id] = np.where(is_cyl[:, None], np.stack([r, hh, 0 * r], -1), [u, u, 0.0])

    geom_aabb = _tile(mjm.geom_aabb.reshape(mjm.ngeom, 2, 3), n)
    geom_rbound = _tile(mjm.geom_rbound, n)
    box_half = geom_size[:, box_geom_id].astype(np.float64)
    cyl = geom_size[:, cylinder_geom_id].astype(np.float64)
    cyl_half = np.stack([cyl[:, 0], cyl[:, 0], cyl[:, 1]], -1)
    for gid, hsz, rb in (
        (box_geom_id, box_half, np.linalg.norm(box_half, axis=-1)),
        (cylinder_geom_id, cyl_half, np.hypot(cyl[:, 0], cyl[:, 1])),
    ):
        geom_aabb[:, gid, 0] = 0.0
        geom_aabb[:, gid, 1] = hsz
        geom_rbound[:, gid] = rb

    geom_friction = _tile(mjm.geom_friction, n)
    mu = np.asarray(params.friction, dtype=np.float64)
    if friction_average:
        mu = 0.5 * (mu + np.asarray(params.ground_friction, dtype=np.float64))
    geom_friction[:, box_geom_id, 0] = mu
    geom_friction[:, cylinder_geom_id, 0] = mu
    if ground_geom_id is not None:
        geom_friction[:, ground_geom_id, 0] = params.ground_friction

    mass = np.asarray(params.mass, dtype=np.float64)
    inertia = np.asarray(params.inertia, dtype=np.float64)
    body_mass = _tile(mjm.body_mass, n)
    body_mass[:, body_id] = mass
    body_inertia = _tile(mjm.body_inertia, n)
    body_inertia[:, body_id] = inertia
    body_ipos = _tile(mjm.body_ipos, n)
    body_ipos[:, body_id] = params.com_offset
    body_iquat = _tile(mjm.body_iquat, n)
    body_iquat[:, body_id] = (1.0, 0.0, 0.0, 0.0)

    body_subtreemass = _tile(mjm.body_subtreemass, n)
    dm = mass - mjm.body_mass[body_id]
    b = body_id
    while True:
        body_subtreemass[:, b] += dm
        if b == 0:
            break
        b = int(mjm.body_parentid[b])

    out = {
        "geom_size": geom_size,
        "geom_rbound": geom_rbound,
        "geom_aabb": geom_aabb,
        "geom_friction": geom_friction,
        "body_mass": body_mass,
        "body_inertia": body_inertia,
        "body_ipos": body_ipos,
        "body_iquat": body_iquat,
        "body_subtreemass": body_subtreemass,
    }

    dof = _free_root_dof(mjm, body_id)
    if dof is not None:
        # A free body's inverse inertia in (COM velocity, angular velocity) is diag(1/m, I^-1); the
        # free joint's translational dofs move the body origin, v_o = v_com + [c]x w (c = COM offset).
        inv_i = 1.0 / inertia
        c = np.asarray(params.com_offset, dtype=np.float64)
        sk = _skew(c)
        trans = 1.0 / mass + np.einsum("nij,nj,nij->n", sk, inv_i, sk) / 3.0
        body_invweight0 = _tile(mjm.body_invweight0, n)
        body_invweight0[:, body_id, 0] = 1.0 / mass
        body_invweight0[:, body_id, 1] = inv_i.mean(-1)
        dof_invweight0 = _tile(mjm.dof_invweight0, n)
        dof_invweight0[:, dof : dof + 3] = trans[:, None]
        dof_invweight0[:, dof + 3 : dof + 6] = inv_i.mean(-1)[:, None]
        out["body_invweight0"] = body_invweight0
        out["dof_invweight0"] = dof_invweight0
    return out


def apply_object_batch(m, arrays: dict[str, np.ndarray]) -> None:
    """Write `object_batch_arrays` output into a mujoco_warp Model `m` (fields become per-world).

    A field already batched to nworld is assigned in place (pointers kept, CUDA graphs stay valid);
    otherwise a new per-world array replaces it, so call this before capturing graphs.
    """
    import warp as wp

    for name, arr in arrays.items():
        cur = getattr(m, name, None)
        if not isinstance(cur, wp.array):
            raise ObjectSceneError(f"apply_object_batch: Model has no array field {name!r}")
        if cur.shape == arr.shape[: cur.ndim] and cur.shape[0] == arr.shape[0]:
            cur.assign(arr.astype(np.float32))
            continue
        new = wp.array(
            arr.astype(np.float32), dtype=cur.dtype, shape=arr.shape[: cur.ndim], device=cur.device
        )
        new._is_batched = True  # as mujoco_warp.put_model marks its own batched fields
        setattr(m, name, new)
