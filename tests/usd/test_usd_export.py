"""USD export of a plain-MuJoCo rollout, read back with pxr."""

import mujoco
import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom

from helom.usd import UsdExportError, export_rollout_usd, grid_offsets, kinematics_rollout

XML = """<mujoco>
<asset><mesh name="tet" vertex="0 0 0  .2 0 0  0 .2 0  0 0 .2"/></asset>
<worldbody>
  <light pos="0 0 3"/>
  <geom name="floor" type="plane" size="0 0 .1" rgba=".6 .6 .6 1"/>
  <body name="box" pos="0 0 .5"><freejoint/>
    <geom name="box_geom" type="box" size=".1 .2 .3" rgba="1 0 0 1"/>
    <geom type="sphere" size=".05" pos="0 0 .35" rgba="0 1 0 .5"/>
  </body>
  <body name="pend" pos="1 0 1"><joint type="hinge" axis="0 1 0"/>
    <geom type="capsule" fromto="0 0 0 .3 0 0" size=".03"/>
    <geom type="cylinder" size=".05 .02" pos=".3 0 0"/>
    <geom type="ellipsoid" size=".05 .03 .02" pos=".1 0 0"/>
    <geom type="mesh" mesh="tet" pos=".2 0 0"/>
    <geom type="sphere" size=".01" rgba="1 1 1 0"/>
  </body>
</worldbody></mujoco>"""

T, NWORLD, EVERY = 12, 2, 5


def _rollout():
    m = mujoco.MjModel.from_xml_string(XML)
    xpos, xquat, qpos = [], [], []
    for w in range(NWORLD):
        d = mujoco.MjData(m)
        d.qvel[0] = 0.5 * w  # the second world slides, the first does not
        d.qvel[6] = 2.0
        mujoco.mj_forward(m, d)
        px, qx, qp = [], [], []
        for _ in range(T):
            px.append(d.xpos.copy())
            qx.append(d.xquat.copy())
            qp.append(d.qpos.copy())
            for _ in range(EVERY):
                mujoco.mj_step(m, d)
        xpos.append(px), xquat.append(qx), qpos.append(qp)
    tr = (1, 0, 2, 3)
    return m, np.transpose(xpos, tr), np.transpose(xquat, tr), np.transpose(qpos, (1, 0, 2))


def test_export_and_read_back(tmp_path):
    m, xpos, xquat, _ = _rollout()
    dt = EVERY * m.opt.timestep
    target = np.broadcast_to([1.5, 0.5, 0.0], (T, NWORLD, 3)).copy()
    target[:, :, 0] += np.linspace(0, 1, T)[:, None]
    path = export_rollout_usd(tmp_path / "roll.usda", m, xpos, xquat, dt, spacing=4.0, target_pos=target)
    assert not list(tmp_path.glob(".tmp-*"))

    stage = Usd.Stage.Open(str(path))
    assert stage.GetTimeCodesPerSecond() == pytest.approx(1 / dt)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, T - 1)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    types = {}
    for prim in stage.Traverse():
        types[prim.GetTypeName()] = types.get(prim.GetTypeName(), 0) + 1
    # per world: 7 visible geoms (the alpha-0 sphere is left out) + floor; the target slab and bar
    assert types["Cube"] == NWORLD * 3 and types["Sphere"] == NWORLD * 2
    assert types["Capsule"] == types["Cylinder"] == NWORLD
    assert types["Mesh"] == NWORLD * 2  # plane + tet
    # Xforms: /Scene, per world: World_i, world, box, pend, target
    assert types["Xform"] == 1 + NWORLD * 5
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Scene/World_1/pend/geom_6"))
    assert len(mesh.GetPointsAttr().Get()) == 4  # the prototype's points, through the reference

    cache = UsdGeom.XformCache()
    offsets = grid_offsets(NWORLD, 4.0)
    for w in range(NWORLD):
        body = UsdGeom.Xformable(stage.GetPrimAtPath(f"/Scene/World_{w}/box"))
        translate = [
            op for op in body.GetOrderedXformOps() if op.GetOpType() == UsdGeom.XformOp.TypeTranslate
        ][0]
        assert translate.GetAttr().GetNumTimeSamples() == T
        for k in (0, 7, T - 1):
            cache.SetTime(Usd.TimeCode(k))
            for name, b in (("box", 1), ("pend", 2)):
                mat = cache.GetLocalToWorldTransform(stage.GetPrimAtPath(f"/Scene/World_{w}/{name}"))
                np.testing.assert_allclose(
                    np.array(mat.ExtractTranslation()), xpos[k, w, b] + offsets[w], atol=1e-9
                )
                q = mat.ExtractRotationQuat()
                qs = np.array([q.GetReal(), *q.GetImaginary()])
                assert abs(np.dot(qs, xquat[k, w, b])) == pytest.approx(1.0, abs=1e-9)
            marker = cache.GetLocalToWorldTransform(stage.GetPrimAtPath(f"/Scene/World_{w}/target"))
            np.testing.assert_allclose(
                np.array(marker.ExtractTranslation()), target[k, w] + offsets[w], atol=1e-9
            )
    # the geom's own offset inside its body
    cache.SetTime(Usd.TimeCode(3))
    sph = cache.GetLocalToWorldTransform(stage.GetPrimAtPath("/Scene/World_0/box/geom_2"))
    assert np.array(sph.ExtractTranslation()) == pytest.approx(
        xpos[3, 0, 1] + _rot(xquat[3, 0, 1]) @ [0, 0, 0.35]
    )
    color = UsdGeom.Gprim(stage.GetPrimAtPath("/Scene/World_0/box/box_geom")).GetDisplayColorAttr().Get()
    assert color[0] == Gf.Vec3f(1, 0, 0)


def _rot(q):
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, q)
    return r.reshape(3, 3)


def test_single_world_from_qpos_and_bad_input(tmp_path):
    m, _, _, qpos = _rollout()
    xpos, xquat = kinematics_rollout(m, qpos[:, 0])
    path = export_rollout_usd(tmp_path / "one.usdc", m, xpos, xquat, 0.02)
    stage = Usd.Stage.Open(str(path))
    assert stage.GetPrimAtPath("/Scene/World_0/box").IsValid()
    assert not stage.GetPrimAtPath("/Scene/World_1").IsValid()
    # per-world sizes: a geom shrunk to a speck (the unused object geom) is left out of that world
    sizes = np.stack([m.geom_size, m.geom_size])
    sizes[1, 1] = 1e-3
    xp2, xq2 = np.stack([xpos, xpos], 1), np.stack([xquat, xquat], 1)
    stage = Usd.Stage.Open(str(export_rollout_usd(tmp_path / "two.usda", m, xp2, xq2, 0.02, geom_size=sizes)))
    assert stage.GetPrimAtPath("/Scene/World_0/box/box_geom").IsValid()
    assert not stage.GetPrimAtPath("/Scene/World_1/box/box_geom").IsValid()
    with pytest.raises(UsdExportError, match="xquat"):
        export_rollout_usd(tmp_path / "bad.usda", m, xpos, np.zeros_like(xquat), 0.02)
    with pytest.raises(UsdExportError, match="xpos"):
        export_rollout_usd(tmp_path / "bad.usda", m, xpos[:, :2], xquat, 0.02)
    with pytest.raises(UsdExportError, match="sample_precision"):
        export_rollout_usd(tmp_path / "bad.usda", m, xpos, xquat, 0.02, sample_precision="half")
    assert not (tmp_path / "bad.usda").exists()


def test_coacd_pieces_become_meshes(tmp_path):
    from helom.objects import IrregularSpec, get_irregular, irregular_mjcf, standalone_mjcf

    obj = get_irregular(IrregularSpec(kind="T", seed=1, size=(0.4, 0.4, 0.5), mass=6.0), cache_dir=tmp_path)
    m = mujoco.MjModel.from_xml_string(standalone_mjcf(irregular_mjcf(obj, name="obj")))
    xpos, xquat = kinematics_rollout(m, np.tile(m.qpos0, (2, 1)))
    stage = Usd.Stage.Open(str(export_rollout_usd(tmp_path / "obj.usda", m, xpos, xquat, 0.02)))
    geoms = [p for p in stage.GetPrimAtPath("/Scene/World_0/obj").GetChildren() if p.IsA(UsdGeom.Mesh)]
    assert len(geoms) == len(obj.piece_paths) >= 2
    for g, piece in zip(geoms, obj.pieces(), strict=True):
        npts = len(UsdGeom.Mesh(g).GetPointsAttr().Get())
        assert npts == len(piece.vertices)
