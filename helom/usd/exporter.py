"""Write a rollout of a MuJoCo model as a USD stage (usd-core's `pxr`).

Layout (Z up, metres, time code k = control step k, timeCodesPerSecond = 1 / dt):

    /Scene                         Xform, default prim
      /Prototypes                  class prims: one UsdGeom.Mesh per MuJoCo mesh (never drawn)
      /World_<i>                   Xform, static translate = the world's layout offset
        /world                     static geoms of MuJoCo's world body (ground plane, ...)
        /<body>                    Xform per moving body: time-sampled translate + orient (world frame)
          /<geom>                  static local pose (geom_pos, geom_quat) and the shape:
                                   Cube (scaled), Sphere, Capsule, Cylinder, scaled Sphere
                                   (ellipsoid), a Mesh quad (plane), or a Mesh referencing its prototype
        /target                    optional marker: time-sampled pose, translucent slab + heading bar

Bodies are written flat under their world (not nested like the kinematic tree) because the rollout
holds world-frame poses. Colours come from geom_rgba (or the material's rgba when the geom keeps the
default colour), alpha goes to displayOpacity; geoms with alpha 0, in groups not listed, or smaller
than `min_size` (the unused object geom of a world) are left out.
"""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)
_PRECISION = {
    "double": (UsdGeom.XformOp.PrecisionDouble, Gf.Vec3d, Gf.Quatd),
    "float": (UsdGeom.XformOp.PrecisionFloat, Gf.Vec3f, Gf.Quatf),
}


class UsdExportError(ValueError):
    """Bad rollout arrays; the message names the argument and the expected shape."""


def _ident(name: str, fallback: str, used: set[str]) -> str:
    s = re.sub(r"[^A-Za-z0-9_]", "_", name) or fallback
    if s[0].isdigit():
        s = "_" + s
    base, k = s, 1
    while s in used:
        s = f"{base}_{k}"
        k += 1
    used.add(s)
    return s


def _as_batched(name: str, a, t: int | None, nworld: int | None, tail: tuple[int, ...]) -> np.ndarray:
    """Bring `a` to (T, nworld, *tail): (T, *tail) means one world; missing T/world axes broadcast."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape[-len(tail) :] != tail:
        raise UsdExportError(f"{name}: expected trailing shape {tail}, got {a.shape}")
    lead = a.shape[: a.ndim - len(tail)]
    if len(lead) == 0:
        a = a[None, None]
    elif len(lead) == 1:
        a = a[:, None] if t is None or lead[0] == t else a[None]
    elif len(lead) > 2:
        raise UsdExportError(f"{name}: expected (T, {tail}) or (T, nworld, {tail}), got {a.shape}")
    if t is not None or nworld is not None:
        want = (t or a.shape[0], nworld or a.shape[1], *tail)
        try:
            a = np.broadcast_to(a, want)
        except ValueError as e:
            raise UsdExportError(f"{name}: shape {a.shape} does not match (T, nworld) = {want[:2]}") from e
    return a


def _unit_quat(name: str, q: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = np.argwhere(np.abs(norm[..., 0] - 1.0) > 0.1)
    if len(bad):
        idx = tuple(int(i) for i in bad[0])
        raise UsdExportError(
            f"{name}: quaternion at index {idx} has norm {float(norm[idx][0]):.3g}; "
            "expected unit (w, x, y, z) quaternions (MjData.xquat is zero until mj_kinematics has run)"
        )
    return q / norm


def grid_offsets(nworld: int, spacing: float) -> np.ndarray:
    """Worlds on a near-square grid in the xy plane, `spacing` metres apart."""
    ncol = int(np.ceil(np.sqrt(nworld)))
    i = np.arange(nworld)
    return np.stack([(i % ncol) * spacing, -(i // ncol) * spacing, np.zeros(nworld)], -1)


def kinematics_rollout(mjm: mujoco.MjModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame body poses (xpos (..., nbody, 3), xquat (..., nbody, 4) w,x,y,z) from qpos (..., nq)."""
    qpos = np.asarray(qpos, dtype=np.float64)
    if qpos.shape[-1] != mjm.nq:
        raise UsdExportError(f"qpos: expected last dim nq={mjm.nq}, got {qpos.shape}")
    flat = qpos.reshape(-1, mjm.nq)
    d = mujoco.MjData(mjm)
    xpos = np.empty((flat.shape[0], mjm.nbody, 3))
    xquat = np.empty((flat.shape[0], mjm.nbody, 4))
    for k, q in enumerate(flat):
        d.qpos[:] = q
        mujoco.mj_kinematics(mjm, d)
        xpos[k], xquat[k] = d.xpos, d.xquat
    return xpos.reshape(*qpos.shape[:-1], mjm.nbody, 3), xquat.reshape(*qpos.shape[:-1], mjm.nbody, 4)


def _color(mjm: mujoco.MjModel, g: int) -> np.ndarray:
    rgba = np.asarray(mjm.geom_rgba[g], dtype=np.float32)
    mat = mjm.geom_matid[g]
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = np.asarray(mjm.mat_rgba[mat], dtype=np.float32)
    return rgba


def _set_color(gprim, rgba: np.ndarray) -> None:
    gprim.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, rgba[:3]))]))
    if rgba[3] < 1.0:
        gprim.CreateDisplayOpacityAttr(Vt.FloatArray([float(rgba[3])]))


def _set_local_pose(xf, pos, quat, scale=None) -> None:
    xf = UsdGeom.Xformable(xf)
    xf.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, pos)))
    xf.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Quatd(float(quat[0]), *map(float, quat[1:])))
    if scale is not None:
        xf.AddScaleOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, scale)))


def _write_prototypes(stage, mjm: mujoco.MjModel, root: str, used_meshes: set[int]) -> dict[int, str]:
    paths = {}
    if not used_meshes:
        return paths
    proto_root = stage.CreateClassPrim(f"{root}/Prototypes")
    names: set[str] = set()
    for mid in sorted(used_meshes):
        name = _ident(mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_MESH, mid) or "", f"mesh_{mid}", names)
        path = f"{proto_root.GetPath()}/{name}"
        mesh = UsdGeom.Mesh.Define(stage, Sdf.Path(path))
        va, vn = mjm.mesh_vertadr[mid], mjm.mesh_vertnum[mid]
        fa, fn = mjm.mesh_faceadr[mid], mjm.mesh_facenum[mid]
        verts = np.asarray(mjm.mesh_vert[va : va + vn], dtype=np.float32)
        faces = np.asarray(mjm.mesh_face[fa : fa + fn], dtype=np.int32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(verts))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(fn, 3, dtype=np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1)))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        lo, hi = verts.min(0), verts.max(0)
        mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
        paths[mid] = path
    return paths


def _write_geom(
    stage, mjm, g: int, parent: str, name: str, size: np.ndarray, protos: dict, plane_size: float
):
    gt = mjm.geom_type[g]
    path = Sdf.Path(f"{parent}/{name}")
    pos, quat, scale = mjm.geom_pos[g], mjm.geom_quat[g], None
    T = mujoco.mjtGeom
    if gt == T.mjGEOM_BOX:
        prim = UsdGeom.Cube.Define(stage, path)
        prim.CreateSizeAttr(2.0)
        scale = size
    elif gt == T.mjGEOM_SPHERE:
        prim = UsdGeom.Sphere.Define(stage, path)
        prim.CreateRadiusAttr(float(size[0]))
    elif gt == T.mjGEOM_ELLIPSOID:
        prim = UsdGeom.Sphere.Define(stage, path)
        prim.CreateRadiusAttr(1.0)
        scale = size
    elif gt == T.mjGEOM_CAPSULE:
        prim = UsdGeom.Capsule.Define(stage, path)
        prim.CreateRadiusAttr(float(size[0]))
        prim.CreateHeightAttr(float(2 * size[1]))
        prim.CreateAxisAttr(UsdGeom.Tokens.z)
    elif gt == T.mjGEOM_CYLINDER:
        prim = UsdGeom.Cylinder.Define(stage, path)
        prim.CreateRadiusAttr(float(size[0]))
        prim.CreateHeightAttr(float(2 * size[1]))
        prim.CreateAxisAttr(UsdGeom.Tokens.z)
    elif gt == T.mjGEOM_PLANE:
        hx = float(size[0]) if size[0] > 0 else plane_size
        hy = float(size[1]) if size[1] > 0 else plane_size
        prim = UsdGeom.Mesh.Define(stage, path)
        prim.CreatePointsAttr(
            Vt.Vec3fArray(
                [Gf.Vec3f(-hx, -hy, 0), Gf.Vec3f(hx, -hy, 0), Gf.Vec3f(hx, hy, 0), Gf.Vec3f(-hx, hy, 0)]
            )
        )
        prim.CreateFaceVertexCountsAttr(Vt.IntArray([4]))
        prim.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 3]))
        prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        prim.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-hx, -hy, 0), Gf.Vec3f(hx, hy, 0)]))
    elif gt == T.mjGEOM_MESH:
        prim = UsdGeom.Mesh.Define(stage, path)
        prim.GetPrim().GetReferences().AddInternalReference(Sdf.Path(protos[int(mjm.geom_dataid[g])]))
    else:
        return None  # height fields and SDFs are not exported
    _set_local_pose(prim, pos, quat, scale)
    _set_color(prim, _color(mjm, g))
    return prim


def export_rollout_usd(
    path: str | Path,
    mjm: mujoco.MjModel,
    xpos: np.ndarray,
    xquat: np.ndarray,
    dt: float,
    *,
    world_offsets: np.ndarray | None = None,
    spacing: float = 3.0,
    geom_size: np.ndarray | None = None,
    geom_groups: tuple[int, ...] = (0, 1, 2),
    min_size: float = 5e-3,
    target_pos: np.ndarray | None = None,
    target_quat: np.ndarray | None = None,
    target_size: tuple[float, float, float] | np.ndarray = (0.25, 0.25, 0.01),
    plane_size: float = 10.0,
    doc: str | None = None,
    sample_precision: str = "double",
) -> Path:
    """Write the rollout to `path` (.usda text or .usd/.usdc binary) and return the path.

    xpos (T, nbody, 3) / xquat (T, nbody, 4) for one world, or (T, nworld, nbody, ...) for several;
    quaternions are MuJoCo's (w, x, y, z). `dt` is the time between samples (the control period).
    `world_offsets` (nworld, 3) places the worlds; default: a grid `spacing` apart (0 overlays them).
    `geom_size` (ngeom, 3) or (nworld, ngeom, 3) overrides mjm.geom_size (per-world object sizes).
    `target_pos` (T, [nworld,] 3) and `target_quat` (..., 4) add a time-sampled target marker
    (static if given without the T axis); `target_size` its half extents, (3,) or (nworld, 3).
    `doc` goes to the root layer's documentation (what the stage shows, where it came from).
    `sample_precision` "float" stores the time-sampled body poses in 32 bits (half the file; 0.1 um at
    1 m, plenty to look at) instead of "double".
    """
    if sample_precision not in _PRECISION:
        raise UsdExportError(
            f"sample_precision: expected one of {sorted(_PRECISION)}, got {sample_precision!r}"
        )
    prec, vec3, quat = _PRECISION[sample_precision]
    if dt <= 0:
        raise UsdExportError(f"dt: expected a positive control period, got {dt}")
    xp = np.asarray(xpos, dtype=np.float64)
    if xp.ndim not in (3, 4):
        raise UsdExportError(f"xpos: expected (T, nbody, 3) or (T, nworld, nbody, 3), got {xp.shape}")
    t = xp.shape[0]
    xp = _as_batched("xpos", xp, t, None, (mjm.nbody, 3))
    nworld = xp.shape[1]
    xq = _as_batched("xquat", xquat, t, nworld, (mjm.nbody, 4))
    xq = _unit_quat("xquat", xq)
    offsets = (
        grid_offsets(nworld, spacing)
        if world_offsets is None
        else np.asarray(world_offsets, dtype=np.float64)
    )
    if offsets.shape != (nworld, 3):
        raise UsdExportError(f"world_offsets: expected ({nworld}, 3), got {offsets.shape}")
    gsize = (
        np.broadcast_to(mjm.geom_size, (nworld, mjm.ngeom, 3)) if geom_size is None else np.asarray(geom_size)
    )
    if gsize.ndim == 2:
        gsize = gsize[None]
    if gsize.shape[1:] != (mjm.ngeom, 3) or gsize.shape[0] not in (1, nworld):
        raise UsdExportError(
            f"geom_size: expected ({mjm.ngeom}, 3) or ({nworld}, {mjm.ngeom}, 3), got {gsize.shape}"
        )
    gsize = np.broadcast_to(gsize, (nworld, mjm.ngeom, 3))
    tpos = tquat = None
    if target_pos is not None:
        tpos = _as_batched("target_pos", target_pos, t, nworld, (3,))
        tq = np.array([1.0, 0, 0, 0]) if target_quat is None else target_quat
        tquat = _unit_quat("target_quat", _as_batched("target_quat", tq, t, nworld, (4,)))
        tsize = np.asarray(target_size, dtype=np.float64)
        if tsize.shape not in ((3,), (nworld, 3)):
            raise UsdExportError(f"target_size: expected (3,) or ({nworld}, 3), got {tsize.shape}")
        tsize = np.broadcast_to(tsize, (nworld, 3))

    def visible(g: int, w: int) -> bool:
        if mjm.geom_group[g] not in geom_groups or _color(mjm, g)[3] <= 0:
            return False
        if mjm.geom_type[g] in (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_MESH):
            return True
        return float(np.max(gsize[w, g])) >= min_size

    path = Path(path)
    if path.suffix not in (".usd", ".usda", ".usdc"):
        raise UsdExportError(f"path {path}: expected a .usd, .usda or .usdc file name")
    stage = Usd.Stage.CreateInMemory()
    if doc:
        stage.GetRootLayer().documentation = doc
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(1.0 / dt)
    stage.SetFramesPerSecond(1.0 / dt)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(t - 1)
    root = UsdGeom.Xform.Define(stage, "/Scene")
    stage.SetDefaultPrim(root.GetPrim())
    used_meshes = {
        int(mjm.geom_dataid[g]) for g in range(mjm.ngeom) if mjm.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
    }
    protos = _write_prototypes(stage, mjm, "/Scene", used_meshes)

    body_used: set[str] = {"world", "target", "Prototypes"}
    body_names = ["world"] + [
        _ident(mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_BODY, b) or "", f"body_{b}", body_used)
        for b in range(1, mjm.nbody)
    ]
    geom_used: set[str] = set()
    geom_names = [
        _ident(mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_GEOM, g) or "", f"geom_{g}", geom_used)
        for g in range(mjm.ngeom)
    ]
    times = [Usd.TimeCode(k) for k in range(t)]
    for w in range(nworld):
        wpath = f"/Scene/World_{w}"
        wxf = UsdGeom.Xform.Define(stage, wpath)
        wxf.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, offsets[w])))
        for b in range(mjm.nbody):
            bpath = f"{wpath}/{body_names[b]}"
            bxf = UsdGeom.Xform.Define(stage, bpath)
            if b > 0:
                top = bxf.AddTranslateOp(prec)
                oop = bxf.AddOrientOp(prec)
                for k in range(t):
                    top.Set(vec3(*xp[k, w, b]), times[k])
                    q = xq[k, w, b]
                    oop.Set(quat(q[0], q[1], q[2], q[3]), times[k])
            for g in range(mjm.body_geomadr[b], mjm.body_geomadr[b] + mjm.body_geomnum[b]):
                if visible(g, w):
                    _write_geom(stage, mjm, g, bpath, geom_names[g], gsize[w, g], protos, plane_size)
        if tpos is not None:
            _write_target(stage, f"{wpath}/target", tpos[:, w], tquat[:, w], tsize[w], times)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")  # exported whole, then renamed: never half a file
    if not stage.GetRootLayer().Export(str(tmp)):
        raise UsdExportError(f"path {path}: USD could not write {tmp}")
    tmp.replace(path)
    return path


def _write_target(stage, path: str, pos: np.ndarray, quat: np.ndarray, size, times) -> None:
    xf = UsdGeom.Xform.Define(stage, path)
    top = xf.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble)
    oop = xf.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
    static = np.all(pos == pos[:1]) and np.all(quat == quat[:1])
    for k in range(1 if static else len(times)):
        tc = Usd.TimeCode.Default() if static else times[k]
        top.Set(Gf.Vec3d(*pos[k]), tc)
        oop.Set(Gf.Quatd(quat[k, 0], quat[k, 1], quat[k, 2], quat[k, 3]), tc)
    sx, sy, sz = (float(s) for s in size)
    slab = UsdGeom.Cube.Define(stage, f"{path}/slab")
    slab.CreateSizeAttr(2.0)
    _set_local_pose(slab, (0, 0, sz), (1, 0, 0, 0), (sx, sy, sz))
    _set_color(slab, np.array([0.1, 0.8, 0.2, 0.35]))
    bar = UsdGeom.Cube.Define(stage, f"{path}/heading")
    bar.CreateSizeAttr(2.0)
    _set_local_pose(bar, (0.5 * sx, 0, 2 * sz + 0.01), (1, 0, 0, 0), (0.5 * sx, 0.1 * sy, 0.01))
    _set_color(bar, np.array([0.1, 0.6, 0.1, 1.0]))
