"""kernels/domain_rand.py on a batched mujoco_warp Model of the test quadruped."""

import dataclasses
from pathlib import Path

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import warp as wp

from kernels.domain_rand import DR_PARAMS, DomainRandConfig, DomainRandomizer, batch_sizes

NWORLD = 6
XML = Path(__file__).parent / "assets" / "quadruped.xml"


@pytest.fixture(scope="module")
def mjm():
    return mujoco.MjModel.from_xml_path(str(XML))


def col(name):
    return DR_PARAMS.index(name)


def test_randomize_masked_worlds(mjm):
    cfg = DomainRandConfig()
    m = mjw.put_model(mjm, batch_sizes=batch_sizes(NWORLD))
    trunk = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    dr = DomainRandomizer(m, NWORLD, cfg, com_bodyid=trunk)
    np.testing.assert_allclose(dr.params.numpy()[0], [mjm.geom_friction[0, 0], 0, 0, 0, 1, 1, 1, 1])

    mask = np.array([1, 0, 1, 1, 0, 1], np.int32)
    dr.randomize(wp.array(mask, dtype=int))
    p = dr.params.numpy().copy()
    on, off = mask == 1, mask == 0

    ranges = [
        cfg.friction,
        cfg.com_x,
        cfg.com_y,
        cfg.com_z,
        cfg.mass_scale,
        cfg.inertia_scale,
        cfg.kp_kd_scale,
        cfg.kp_kd_scale,
    ]
    for k, (lo, hi) in enumerate(ranges):
        assert np.all((p[on, k] >= lo) & (p[on, k] <= hi)), DR_PARAMS[k]
    assert len(np.unique(p[on, col("friction")])) == on.sum()  # one independent draw per world
    np.testing.assert_allclose(
        p[off], np.tile([mjm.geom_friction[0, 0], 0, 0, 0, 1, 1, 1, 1], (off.sum(), 1))
    )

    fr = m.geom_friction.numpy()
    np.testing.assert_allclose(fr[on][:, :, 0], np.repeat(p[on, col("friction")][:, None], mjm.ngeom, 1))
    np.testing.assert_allclose(
        fr[on][:, :, 1:], np.broadcast_to(mjm.geom_friction[:, 1:], (on.sum(), mjm.ngeom, 2)), rtol=1e-6
    )
    np.testing.assert_allclose(
        fr[off], np.broadcast_to(mjm.geom_friction, (off.sum(), mjm.ngeom, 3)), rtol=1e-6
    )

    ipos = m.body_ipos.numpy()
    com = p[:, col("com_x") : col("com_z") + 1]
    np.testing.assert_allclose(ipos[on, trunk], mjm.body_ipos[trunk] + com[on], atol=1e-6)
    np.testing.assert_allclose(
        np.delete(ipos[on], trunk, axis=1),
        np.delete(mjm.body_ipos, trunk, 0)[None].repeat(on.sum(), 0),
        atol=1e-6,
    )
    mass = m.body_mass.numpy()
    np.testing.assert_allclose(mass[on], mjm.body_mass[None] * p[on, col("mass_scale"), None], rtol=1e-5)
    np.testing.assert_allclose(mass[off], np.broadcast_to(mjm.body_mass, (off.sum(), mjm.nbody)), rtol=1e-6)
    inertia = m.body_inertia.numpy()
    np.testing.assert_allclose(
        inertia[on], mjm.body_inertia[None] * p[on, col("inertia_scale"), None, None], rtol=1e-5
    )

    gain, bias = m.actuator_gainprm.numpy(), m.actuator_biasprm.numpy()
    kp, kd = mjm.actuator_gainprm[:, 0], -mjm.actuator_biasprm[:, 2]
    s_kp, s_kd = p[on, col("kp_scale"), None], p[on, col("kd_scale"), None]
    np.testing.assert_allclose(gain[on][:, :, 0], kp * s_kp, rtol=1e-5)
    np.testing.assert_allclose(bias[on][:, :, 1], -kp * s_kp, rtol=1e-5)
    np.testing.assert_allclose(bias[on][:, :, 2], -kd * s_kd, rtol=1e-5)
    np.testing.assert_allclose(
        gain[on][:, :, 1:], np.broadcast_to(mjm.actuator_gainprm[:, 1:], (on.sum(), mjm.nu, 9))
    )
    np.testing.assert_allclose(gain[off], np.broadcast_to(mjm.actuator_gainprm, (off.sum(), mjm.nu, 10)))
    np.testing.assert_allclose(bias[off], np.broadcast_to(mjm.actuator_biasprm, (off.sum(), mjm.nu, 10)))

    # re-randomizing starts from the nominal values again (scales never compound)
    dr.randomize(wp.array(mask, dtype=int))
    p2 = dr.params.numpy()
    assert not np.allclose(p2[on], p[on])
    np.testing.assert_allclose(
        m.body_mass.numpy()[on], mjm.body_mass[None] * p2[on, col("mass_scale"), None], rtol=1e-5
    )


def test_seeded_and_subset_ids(mjm):
    def run(seed):
        m = mjw.put_model(mjm, batch_sizes=batch_sizes(NWORLD))
        dr = DomainRandomizer(
            m,
            NWORLD,
            dataclasses.replace(DomainRandConfig(), seed=seed),
            com_bodyid=-1,
            geom_id=[1, 2],
            body_id=[1],
            actuator_id=[0, 5],
        )
        dr.randomize(wp.array(np.ones(NWORLD, np.int32), dtype=int))
        return m, dr.params.numpy().copy()

    m, p = run(3)
    _, p_same = run(3)
    _, p_other = run(4)
    np.testing.assert_array_equal(p, p_same)
    assert not np.allclose(p, p_other)
    fr = m.geom_friction.numpy()
    np.testing.assert_allclose(fr[:, 0, 0], mjm.geom_friction[0, 0])  # geom 0 (floor) not listed
    np.testing.assert_allclose(fr[:, 1, 0], p[:, col("friction")])
    np.testing.assert_allclose(
        m.body_ipos.numpy(), np.broadcast_to(mjm.body_ipos, (NWORLD, mjm.nbody, 3)), atol=1e-7
    )
    np.testing.assert_allclose(
        m.body_mass.numpy()[:, 2:], np.broadcast_to(mjm.body_mass[2:], (NWORLD, mjm.nbody - 2))
    )
    gain = m.actuator_gainprm.numpy()
    np.testing.assert_allclose(gain[:, 1, 0], mjm.actuator_gainprm[1, 0])
    np.testing.assert_allclose(gain[:, 5, 0], mjm.actuator_gainprm[5, 0] * p[:, col("kp_scale")], rtol=1e-5)


def test_unbatched_model_is_rejected(mjm):
    m = mjw.put_model(mjm)
    with pytest.raises(ValueError, match="geom_friction"):
        DomainRandomizer(m, NWORLD, DomainRandConfig(), com_bodyid=1)
