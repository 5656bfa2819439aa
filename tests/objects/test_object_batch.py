"""Per-world model arrays for the box+cylinder object body, checked against plain MuJoCo."""

import mujoco
import numpy as np
import pytest

from helom.objects import (
    CYLINDER,
    ObjectSceneError,
    apply_object_batch,
    object_batch_arrays,
    sample_object_params,
)

# simple="false": the per-world COM offset moves the inertial frame off the body frame.
# Nominal sizes are the largest sampled ones: plain MuJoCo's broadphase uses the body BVH of the
# compiled sizes (mujoco_warp uses the per-world geom_aabb / geom_rbound instead).
XML = """<mujoco><worldbody>
<geom name="ground" type="plane" size="5 5 .1" friction="1 0.005 0.0001"/>
<body name="arm" pos="0 0 1"><joint type="hinge"/><geom type="capsule" size=".05 .2"/></body>
<body name="object" pos="2 0 0.3" simple="false"><freejoint/>
  <inertial pos="0 0 0" mass="10" diaginertia="1 1 1"/>
  <geom name="object_box" type="box" size=".25 .25 .3" mass="0"/>
  <geom name="object_cylinder" type="cylinder" size=".25 .3" mass="0"/>
</body></worldbody></mujoco>"""

FIELDS = ("geom_size", "geom_friction", "body_mass", "body_inertia", "body_ipos", "body_iquat")
DERIVED = ("geom_aabb", "geom_rbound", "body_subtreemass", "body_invweight0", "dof_invweight0")


def _arrays(n=6, seed=3):
    mjm = mujoco.MjModel.from_xml_string(XML)
    p = sample_object_params(n, seed=seed)
    ids = (
        mjm.body("object").id,
        mjm.geom("object_box").id,
        mjm.geom("object_cylinder").id,
        mjm.geom("ground").id,
    )
    return mjm, p, ids, object_batch_arrays(p, mjm, *ids)


def _world_model(arrays, w):
    m = mujoco.MjModel.from_xml_string(XML)
    for k, v in arrays.items():
        getattr(m, k)[:] = v[w].reshape(getattr(m, k).shape)
    return m


def test_layout_and_values():
    mjm, p, (body, gbox, gcyl, ground), a = _arrays()
    n = p.nworld
    assert a["geom_size"].shape == (n, mjm.ngeom, 3) and a["geom_aabb"].shape == (n, mjm.ngeom, 2, 3)
    assert a["body_mass"].shape == (n, mjm.nbody) and a["body_inertia"].shape == (n, mjm.nbody, 3)
    assert a["dof_invweight0"].shape == (n, mjm.nv)
    for w in range(n):
        used, unused = (gcyl, gbox) if p.type[w] == CYLINDER else (gbox, gcyl)
        assert a["geom_size"][w, unused].max() <= 1e-3
        if p.type[w] == CYLINDER:
            np.testing.assert_allclose(
                a["geom_size"][w, gcyl, :2], [p.size[w, 1] / 2, p.size[w, 2] / 2], rtol=1e-6
            )
        else:
            np.testing.assert_allclose(a["geom_size"][w, gbox], p.size[w] / 2, rtol=1e-6)
        assert a["geom_friction"][w, used, 0] == pytest.approx(p.friction[w])
        assert a["geom_friction"][w, ground, 0] == pytest.approx(p.ground_friction[w])
        assert a["body_mass"][w, body] == pytest.approx(p.mass[w])
        np.testing.assert_allclose(a["body_ipos"][w, body], p.com_offset[w], rtol=1e-6)
    # the other bodies and geoms keep the model's values
    np.testing.assert_array_equal(
        a["geom_size"][:, 1], np.broadcast_to(mjm.geom_size[1], (n, 3)).astype(np.float32)
    )
    np.testing.assert_array_equal(a["body_mass"][:, 1], np.float32(mjm.body_mass[1]))


def test_derived_fields_match_mj_setconst():
    _, p, _, a = _arrays()
    for w in range(p.nworld):
        m = _world_model(a, w)
        mujoco.mj_setConst(m, mujoco.MjData(m))
        for k in DERIVED:
            ref = getattr(m, k).reshape(a[k][w].shape)
            np.testing.assert_allclose(a[k][w], ref, rtol=2e-5, atol=1e-7, err_msg=f"{k} world {w}")


def test_object_rests_on_its_used_geom():
    _, p, (body, *_), a = _arrays(n=2, seed=0)
    for w in range(2):
        m = _world_model(a, w)
        d = mujoco.MjData(m)
        for _ in range(300):
            mujoco.mj_step(m, d)
        # COM offset tilts nothing: the object sits on its bottom face at z = height / 2
        assert d.xpos[body, 2] == pytest.approx(p.size[w, 2] / 2, abs=5e-3)


def test_apply_to_mujoco_warp_model():
    import mujoco_warp as mjw

    mjm, p, _, a = _arrays(n=4)
    m = mjw.put_model(mjm)
    apply_object_batch(m, a)
    np.testing.assert_allclose(m.geom_size.numpy(), a["geom_size"])
    np.testing.assert_allclose(m.body_mass.numpy(), a["body_mass"])
    ptr = m.body_mass.ptr
    apply_object_batch(m, a)  # already per-world: assigned in place
    assert m.body_mass.ptr == ptr


def test_bad_ids_named():
    mjm, p, (body, gbox, gcyl, ground), _ = _arrays(n=2)
    with pytest.raises(ObjectSceneError, match="box_geom_id"):
        object_batch_arrays(p, mjm, body, gcyl, gcyl)


def test_friction_average_gives_the_object_geoms_the_contact_coefficient():
    mjm, p, ids, plain = _arrays()
    avg = object_batch_arrays(p, mjm, *ids, friction_average=True)
    _, box, cyl, ground = ids
    for g in (box, cyl):
        np.testing.assert_allclose(plain["geom_friction"][:, g, 0], p.friction)
        np.testing.assert_allclose(avg["geom_friction"][:, g, 0], 0.5 * (p.friction + p.ground_friction))
    np.testing.assert_allclose(avg["geom_friction"][:, ground, 0], p.ground_friction)
    for k in plain:  # nothing else changes
        if k != "geom_friction":
            np.testing.assert_array_equal(avg[k], plain[k])
