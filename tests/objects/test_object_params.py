"""Object parameter sampling (paper's object table) and shape inertia."""

import mujoco
import numpy as np
import pytest

from helom.objects import BOX, CYLINDER, ObjectRanges, box_inertia, cylinder_inertia, sample_object_params


def test_ranges_and_one_to_one_ratio():
    p = sample_object_params(1000, seed=1)
    r = ObjectRanges()
    box, cyl = p.type == BOX, p.type == CYLINDER
    assert box.sum() == cyl.sum() == 500
    assert np.all((p.size[box, 0] >= r.length[0]) & (p.size[box, 0] <= r.length[1]))
    assert np.all((p.size[:, 1] >= r.width[0]) & (p.size[:, 1] <= r.width[1]))
    assert np.all((p.size[:, 2] >= r.height[0]) & (p.size[:, 2] <= r.height[1]))
    np.testing.assert_array_equal(p.size[cyl, 0], p.size[cyl, 1])  # cylinder: diameter = width
    for name, lo, hi in (("mass", 5, 15), ("friction", 0.3, 0.8), ("ground_friction", 0.3, 1.0)):
        v = getattr(p, name)
        assert v.min() >= lo and v.max() <= hi and v.max() - v.min() > 0.9 * (hi - lo), name
    assert np.all(np.abs(p.com_offset) <= 0.05)
    assert np.all(p.restitution == 0)
    assert p.inertia.shape == (1000, 3) and np.all(p.inertia > 0)


def test_seeded_reproducibility():
    a, b, c = (
        sample_object_params(16, seed=7),
        sample_object_params(16, seed=7),
        sample_object_params(16, seed=8),
    )
    for name in ("type", "size", "mass", "friction", "ground_friction", "com_offset", "inertia"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.size, c.size)
    rng = np.random.default_rng(3)
    assert sample_object_params(3, rng).take(slice(0, 2)).nworld == 2


def test_bad_ranges_are_rejected():
    with pytest.raises(ValueError, match="ObjectRanges.mass"):
        sample_object_params(4, ranges=ObjectRanges(mass=(15.0, 5.0)))
    with pytest.raises(ValueError, match="nworld"):
        sample_object_params(0)


def _mujoco_inertia(geom: str) -> np.ndarray:
    """Full inertia matrix MuJoCo computes for a body holding only this geom."""
    m = mujoco.MjModel.from_xml_string(
        f"<mujoco><worldbody><body><freejoint/>{geom}</body></worldbody></mujoco>"
    )
    q = m.body_iquat[1]
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, q)
    r = r.reshape(3, 3)
    return m.body_mass[1], r @ np.diag(m.body_inertia[1]) @ r.T


def test_box_and_cylinder_inertia_vs_formula_and_mujoco():
    m, size = 7.5, np.array([0.4, 0.3, 0.5])
    ib = box_inertia(np.array([m]), size[None])[0]
    np.testing.assert_allclose(ib, m / 12 * np.array([0.09 + 0.25, 0.16 + 0.25, 0.16 + 0.09]))
    mm, full = _mujoco_inertia(
        f'<geom type="box" size="{size[0] / 2} {size[1] / 2} {size[2] / 2}" mass="{m}"/>'
    )
    assert mm == pytest.approx(m)
    np.testing.assert_allclose(full, np.diag(ib), atol=1e-9)

    r, h = 0.2, 0.55
    ic = cylinder_inertia(np.array([m]), np.array([r]), np.array([h]))[0]
    np.testing.assert_allclose(ic, [m * (3 * r * r + h * h) / 12] * 2 + [m * r * r / 2])
    _, full = _mujoco_inertia(f'<geom type="cylinder" size="{r} {h / 2}" mass="{m}"/>')
    np.testing.assert_allclose(full, np.diag(ic), atol=1e-9)
