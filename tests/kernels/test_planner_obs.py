"""kernels/planner_obs.py: o_t^p and x_t^p against numpy, contact flags on synthetic and real contacts."""

from types import SimpleNamespace

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import warp as wp

from kernels.planner_obs import (
    NOBJECT_PARAM,
    PlannerObs,
    PlannerPrivilegedObs,
    pack_object_params,
    planner_obs_size,
    planner_priv_size,
)

NWORLD = 6
NOBS_C = 69
BASE_QADR, OBJ_QADR = 0, 7  # base free joint, then object free joint


def _random_quat(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _quat_to_mat(q):
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _random_state(rng, n):
    qpos = np.zeros((n, 14))
    qpos[:, 0:3] = rng.uniform(-3, 3, (n, 3))
    qpos[:, 3:7] = _random_quat(rng, n)
    qpos[:, 7:10] = rng.uniform(-3, 3, (n, 3))
    qpos[:, 10:14] = _random_quat(rng, n)
    target = np.stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n)], 1)
    return qpos.astype(np.float32), target.astype(np.float32)


def _ref_pose_obs(qpos, target):
    q = qpos.astype(np.float64)
    rb = _quat_to_mat(q[:, 3:7])
    ro = _quat_to_mat(q[:, 10:14])
    pb, po = q[:, 0:3], q[:, 7:10]
    to_base = lambda v: np.einsum("nji,nj->ni", rb, v)  # noqa: E731
    tgt = np.stack([target[:, 0], target[:, 1], po[:, 2]], 1)
    yaw = target[:, 2].astype(np.float64)
    heading = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], 1)
    return np.concatenate([to_base(po - pb), to_base(ro[:, :, 0]), to_base(tgt - pb), to_base(heading)], 1)


def test_planner_obs_matches_numpy():
    rng = np.random.default_rng(0)
    qpos, target = _random_state(rng, NWORLD)
    oc = rng.normal(size=(NWORLD, NOBS_C)).astype(np.float32)
    obs = PlannerObs(NWORLD, base_qposadr=BASE_QADR, object_qposadr=OBJ_QADR, ncontroller_obs=NOBS_C)
    assert obs.nobs == planner_obs_size(NOBS_C) == 81
    ptr = obs.obs_torch.data_ptr()
    obs.compute(wp.array(qpos, dtype=float), wp.array(target, dtype=float), wp.array(oc, dtype=float))
    got = obs.obs.numpy()
    np.testing.assert_allclose(got[:, :12], _ref_pose_obs(qpos, target), atol=1e-5)
    np.testing.assert_array_equal(got[:, 12:], oc)
    assert obs.obs_torch.data_ptr() == ptr
    np.testing.assert_array_equal(obs.obs_torch.numpy(), got)


def test_planner_obs_known_case():
    """Level base at the origin facing +x; object at (1, 2, 0.3) turned 90 deg; target (0, -1), yaw pi."""
    qpos = np.zeros((1, 14), np.float32)
    qpos[0, 3] = 1.0
    qpos[0, 7:10] = [1.0, 2.0, 0.3]
    qpos[0, 10:14] = [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]
    target = np.array([[0.0, -1.0, np.pi]], np.float32)
    obs = PlannerObs(1, base_qposadr=0, object_qposadr=7, ncontroller_obs=1)
    obs.compute(wp.array(qpos), wp.array(target), wp.zeros((1, 1), dtype=float))
    want = [1, 2, 0.3, 0, 1, 0, 0, -1, 0.3, -1, 0, 0, 0]
    np.testing.assert_allclose(obs.obs.numpy()[0], want, atol=1e-6)


def test_planner_obs_rejects_bad_shapes():
    obs = PlannerObs(NWORLD, base_qposadr=0, object_qposadr=7, ncontroller_obs=NOBS_C)
    qpos = wp.zeros((NWORLD, 14), dtype=float)
    with pytest.raises(ValueError, match="planner_obs.py PlannerObs: target"):
        obs.compute(qpos, wp.zeros((NWORLD, 2), dtype=float), wp.zeros((NWORLD, NOBS_C), dtype=float))
    with pytest.raises(ValueError, match="controller_obs"):
        obs.compute(qpos, wp.zeros((NWORLD, 3), dtype=float), wp.zeros((NWORLD, 5), dtype=float))


def _fake_contacts(rows, naconmax=12):
    """rows: (geom0, geom1, worldid, dist, type); slots past len(rows) hold stale foot-object junk."""
    geom = np.full((naconmax, 2), [0, 5], np.int32)  # stale: foot 0 with object, must be ignored
    worldid = np.zeros(naconmax, np.int32)
    dist = np.full(naconmax, -0.01, np.float32)
    ctype = np.ones(naconmax, np.int32)
    for k, (g0, g1, w, dd, t) in enumerate(rows):
        geom[k] = (g0, g1)
        worldid[k], dist[k], ctype[k] = w, dd, t
    contact = SimpleNamespace(
        geom=wp.array(geom, dtype=wp.vec2i),
        worldid=wp.array(worldid, dtype=int),
        dist=wp.array(dist, dtype=float),
        type=wp.array(ctype, dtype=int),
    )
    return SimpleNamespace(contact=contact, nacon=wp.array([len(rows)], dtype=int))


def test_contact_flags_synthetic():
    # geoms: 0 floor, 1 foot L, 2 foot R, 3 other leg, 5 and 6 object
    priv = PlannerPrivilegedObs(4, ngeom=8, foot_geomid=[1, 2], object_geomid=[5, 6])
    rows = [
        (1, 5, 0, -0.001, 1),  # w0: foot L - object
        (6, 2, 0, -0.002, 1),  # w0: object - foot R (reversed order)
        (2, 5, 1, -0.001, 2),  # w1: sensor-only contact: ignored
        (1, 5, 1, 0.004, 1),  # w1: inside a margin, dist > 0: ignored
        (3, 5, 1, -0.01, 1),  # w1: other leg - object: ignored
        (1, 0, 2, -0.01, 1),  # w2: foot - floor: ignored
        (1, 2, 2, -0.01, 1),  # w2: foot - foot: ignored
        (-1, 5, 2, -0.01, 1),  # w2: flex: ignored
        (2, 6, 3, -0.003, 3),  # w3: foot R - object, constraint + sensor bits
        (2, 5, 3, -0.001, 1),  # w3: second contact of the same pair
    ]
    priv.compute_contact(_fake_contacts(rows))
    np.testing.assert_array_equal(priv.contact.numpy(), [[1, 1], [0, 0], [0, 0], [0, 1]])
    # flags are re-zeroed each call
    priv.compute_contact(_fake_contacts([(5, 1, 2, 0.0, 1)]))
    np.testing.assert_array_equal(priv.contact.numpy(), [[0, 0], [0, 0], [1, 0], [0, 0]])


def test_privileged_obs_layout():
    rng = np.random.default_rng(2)
    n = NWORLD
    dims = rng.uniform(0.3, 0.6, (n, 3))
    mass = rng.uniform(5, 15, n)
    com = rng.uniform(-0.05, 0.05, (n, 3))
    inertia = rng.uniform(0.1, 1.0, (n, 3))
    rest = rng.uniform(0, 1, n)
    fric = rng.uniform(0.3, 0.8, n)
    packed = pack_object_params(dims, mass, com, inertia, rest, fric)
    assert packed.shape == (n, NOBJECT_PARAM) and packed.dtype == np.float32
    full = np.einsum("ni,ij->nij", inertia, np.eye(3))
    np.testing.assert_allclose(pack_object_params(dims, mass, com, full, rest, fric), packed)

    priv = PlannerPrivilegedObs(n, ngeom=8, foot_geomid=[1, 2], object_geomid=[5])
    assert priv.npriv == planner_priv_size(2) == 20
    rows = [(1, 5, 0, -0.001, 1), (5, 2, 3, -0.001, 1), (5, 1, 3, -0.001, 1)]
    priv.compute(_fake_contacts(rows), wp.array(packed, dtype=float))
    flags = np.zeros((n, 2), np.float32)
    flags[0, 0] = flags[3] = 1
    want = np.concatenate(
        [dims, mass[:, None], com, full.reshape(n, 9), rest[:, None], flags, fric[:, None]], 1
    )
    np.testing.assert_allclose(priv.priv.numpy(), want, rtol=1e-6)

    # one shared parameter row (nbatch = 1) broadcasts to every world
    priv.compute(_fake_contacts([]), wp.array(packed[:1], dtype=float))
    np.testing.assert_allclose(priv.priv_torch.numpy()[:, 17:19], 0)
    np.testing.assert_allclose(priv.priv.numpy()[:, :17], np.repeat(want[:1, :17], n, 0), rtol=1e-6)


def test_privileged_obs_rejects_bad_input():
    with pytest.raises(ValueError, match="disjoint"):
        PlannerPrivilegedObs(2, ngeom=8, foot_geomid=[1, 2], object_geomid=[2, 5])
    with pytest.raises(ValueError, match="geom ids in \\[0, 8\\)"):
        PlannerPrivilegedObs(2, ngeom=8, foot_geomid=[1, 9], object_geomid=[5])
    priv = PlannerPrivilegedObs(2, ngeom=8, foot_geomid=[1, 2], object_geomid=[5])
    with pytest.raises(ValueError, match="object_params"):
        priv.compute(_fake_contacts([]), wp.zeros((2, 17), dtype=float))
    with pytest.raises(ValueError, match="inertia"):
        pack_object_params(
            np.ones((2, 3)), np.ones(2), np.ones((2, 3)), np.ones((2, 2)), np.ones(2), np.ones(2)
        )


FEET_XML = """
<mujoco>
  <option gravity="0 0 0"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 .1"/>
    <geom name="foot_l" type="sphere" size="0.03" pos="-0.225 0.1 0.5"/>
    <geom name="foot_r" type="sphere" size="0.03" pos="0.575 0 0.5"/>
    <geom name="leg" type="sphere" size="0.03" pos="0 0.225 0.5"/>
    <body name="object" pos="0 0 0.5">
      <freejoint/>
      <geom name="obj_box" type="box" size="0.2 0.2 0.2" mass="5"/>
      <geom name="obj_cyl" type="cylinder" size="0.01 0.01" mass="0.01"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_contact_flags_real_mujoco_warp_scene():
    """World 0: left foot (and a non-foot leg) touch the box; world 1: box moved, right foot touches."""
    mjm = mujoco.MjModel.from_xml_string(FEET_XML)
    mjd = mujoco.MjData(mjm)
    gid = lambda name: mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_GEOM, name)  # noqa: E731
    m = mjw.put_model(mjm)
    d = mjw.put_data(mjm, mjd, nworld=2, nconmax=16, njmax=64)
    qpos = d.qpos.numpy()
    qpos[1, 0] += 0.8  # box spans x in [0.6, 1.0]: foot_r (reaching 0.605) touches
    d.qpos.assign(qpos)
    mjw.step(m, d)
    priv = PlannerPrivilegedObs(
        2,
        ngeom=mjm.ngeom,
        foot_geomid=[gid("foot_l"), gid("foot_r")],
        object_geomid=[gid("obj_box"), gid("obj_cyl")],
    )
    assert d.nacon.numpy()[0] >= 3  # includes the leg contact, which must not count
    priv.compute_contact(d)
    np.testing.assert_array_equal(priv.contact.numpy(), [[1, 0], [0, 1]])
