"""kernels/geometry.py against numpy references on random points and poses."""

import numpy as np
import warp as wp

from kernels.geometry import (
    GEOM_BOX,
    GEOM_CAPSULE,
    GEOM_CYLINDER,
    GEOM_SPHERE,
    object_tilt,
    object_yaw,
    point_box_distance,
    point_capsule_distance,
    point_cylinder_distance,
    point_geom_distance,
    point_sphere_distance,
    yaw_error,
)

GEOM_ELLIPSOID = 4  # not special-cased: falls back to the aabb box


@wp.kernel
def _distances(
    p: wp.array[wp.vec3],
    pos: wp.array[wp.vec3],
    rot: wp.array[wp.mat33],
    size: wp.array[wp.vec3],
    out: wp.array2d[float],
):
    i = wp.tid()
    s = size[i]
    out[i, 0] = point_box_distance(p[i], pos[i], rot[i], s)
    out[i, 1] = point_cylinder_distance(p[i], pos[i], rot[i], s[0], s[1])
    out[i, 2] = point_sphere_distance(p[i], pos[i], s[0])
    out[i, 3] = point_capsule_distance(p[i], pos[i], rot[i], s[0], s[1])
    c = wp.vec3(0.1, -0.05, 0.02)
    out[i, 4] = point_geom_distance(p[i], GEOM_BOX, s, c, s, pos[i], rot[i])
    out[i, 5] = point_geom_distance(p[i], GEOM_CYLINDER, s, c, s, pos[i], rot[i])
    out[i, 6] = point_geom_distance(p[i], GEOM_SPHERE, s, c, s, pos[i], rot[i])
    out[i, 7] = point_geom_distance(p[i], GEOM_CAPSULE, s, c, s, pos[i], rot[i])
    out[i, 8] = point_geom_distance(p[i], GEOM_ELLIPSOID, s, c, s, pos[i], rot[i])


@wp.kernel
def _pose_helpers(q: wp.array[wp.quat], target: wp.array[float], out: wp.array2d[float]):
    i = wp.tid()
    out[i, 0] = object_yaw(q[i])
    out[i, 1] = object_tilt(q[i])
    out[i, 2] = yaw_error(target[i], object_yaw(q[i]))


def _random_quat(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _quat_to_mat(q):
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        1,
    )


def _ref_box(local, half):
    closest = np.clip(local, -half, half)
    return np.linalg.norm(local - closest, axis=-1)


def _ref_cylinder(local, radius, hh):
    r = np.linalg.norm(local[:, :2], axis=1)
    closest_r = np.minimum(r, radius)
    closest_z = np.clip(local[:, 2], -hh, hh)
    return np.hypot(r - closest_r, local[:, 2] - closest_z)


def _ref_capsule(local, radius, hh):
    seg = np.stack([np.zeros_like(hh), np.zeros_like(hh), np.clip(local[:, 2], -hh, hh)], 1)
    return np.maximum(np.linalg.norm(local - seg, axis=1) - radius, 0.0)


def test_distances_match_numpy():
    rng = np.random.default_rng(0)
    n = 400
    size = rng.uniform(0.1, 0.4, (n, 3)).astype(np.float32)
    pos = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
    rot = _quat_to_mat(_random_quat(rng, n)).astype(np.float32)
    # Half the points near the shape (many inside), half farther out.
    p = pos + rng.uniform(-0.5, 0.5, (n, 3)) * np.where(np.arange(n)[:, None] < n // 2, 0.6, 3.0)
    p = p.astype(np.float32)
    out = wp.zeros((n, 9), dtype=float)
    wp.launch(
        _distances,
        dim=n,
        inputs=[
            wp.array(p, dtype=wp.vec3),
            wp.array(pos, dtype=wp.vec3),
            wp.array(rot, dtype=wp.mat33),
            wp.array(size, dtype=wp.vec3),
        ],
        outputs=[out],
    )
    got = out.numpy()
    local = np.einsum("nji,nj->ni", rot.astype(np.float64), (p - pos).astype(np.float64))
    box = _ref_box(local, size)
    cyl = _ref_cylinder(local, size[:, 0], size[:, 1])
    sph = np.maximum(np.linalg.norm(p - pos, axis=1) - size[:, 0], 0.0)
    cap = _ref_capsule(local, size[:, 0], size[:, 1])
    aabb = _ref_box(local - np.array([0.1, -0.05, 0.02]), size)
    for k, ref in enumerate([box, cyl, sph, cap, box, cyl, sph, cap, aabb]):
        np.testing.assert_allclose(got[:, k], ref, atol=2e-6, err_msg=f"column {k}")
    assert (box == 0).sum() > 20 and (box > 0).sum() > 100  # both regimes exercised
    assert (got >= 0).all()


def test_inside_points_are_zero_and_surface_points_too():
    half = np.array([0.2, 0.3, 0.1], np.float32)
    pts = np.array([[0, 0, 0], [0.19, 0.29, 0.09], [0.2, 0.0, 0.0], [0.5, 0.0, 0.0]], np.float32)
    out = wp.zeros((4, 9), dtype=float)
    eye = np.repeat(np.eye(3, dtype=np.float32)[None], 4, 0)
    wp.launch(
        _distances,
        dim=4,
        inputs=[
            wp.array(pts, dtype=wp.vec3),
            wp.zeros(4, dtype=wp.vec3),
            wp.array(eye, dtype=wp.mat33),
            wp.array(np.repeat(half[None], 4, 0), dtype=wp.vec3),
        ],
        outputs=[out],
    )
    box = out.numpy()[:, 0]
    np.testing.assert_allclose(box, [0.0, 0.0, 0.0, 0.3], atol=1e-6)


def test_yaw_tilt_and_yaw_error():
    rng = np.random.default_rng(1)
    n = 200
    q = _random_quat(rng, n).astype(np.float32)
    target = rng.uniform(-np.pi, np.pi, n).astype(np.float32)
    out = wp.zeros((n, 3), dtype=float)
    wp.launch(_pose_helpers, dim=n, inputs=[wp.array(q, dtype=wp.quat), wp.array(target)], outputs=[out])
    got = out.numpy()
    r = _quat_to_mat(q.astype(np.float64))
    yaw = np.arctan2(r[:, 1, 0], r[:, 0, 0])
    tilt = np.arccos(np.clip(r[:, 2, 2], -1, 1))
    err = (target - yaw + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(got[:, 0], yaw, atol=2e-5)
    np.testing.assert_allclose(got[:, 1], tilt, atol=1e-3)  # acos is ill-conditioned near 0 / pi
    # Compare wrapped errors on the circle (both ends of [-pi, pi) are the same angle).
    np.testing.assert_allclose(np.sin(got[:, 2]), np.sin(err), atol=2e-5)
    np.testing.assert_allclose(np.cos(got[:, 2]), np.cos(err), atol=2e-5)
    assert (got[:, 2] >= -np.pi - 1e-6).all() and (got[:, 2] < np.pi + 1e-6).all()


def test_tilt_known_angles():
    angles = np.radians([0.0, 10.0, 40.0, 90.0])
    # rotations about x, y and a horizontal diagonal axis, all with an extra yaw that must not matter
    qs = []
    for axis in ([1, 0, 0], [0, 1, 0], [1, 1, 0]):
        a = np.asarray(axis, float) / np.linalg.norm(axis)
        for ang in angles:
            tilt = np.concatenate([[np.cos(ang / 2)], np.sin(ang / 2) * a])
            yaw = np.array([np.cos(0.4), 0, 0, np.sin(0.4)])  # 0.8 rad about z, applied first
            w1, v1 = tilt[0], tilt[1:]
            w2, v2 = yaw[0], yaw[1:]
            qs.append(np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)]))
    q = np.array(qs, np.float32)
    out = wp.zeros((len(q), 3), dtype=float)
    wp.launch(
        _pose_helpers,
        dim=len(q),
        inputs=[wp.array(q, dtype=wp.quat), wp.zeros(len(q), dtype=float)],
        outputs=[out],
    )
    np.testing.assert_allclose(out.numpy()[:, 1], np.tile(angles, 3), atol=1e-3)
