"""Irregular objects: trimesh shape, coacd pieces, cache, and the MuJoCo body built from them.

One small L-shaped object is decomposed once per session (coacd ~0.2 s at resolution 500)."""

import json

import mujoco
import numpy as np
import pytest
import trimesh

import helom.objects.irregular as irr
from helom.objects import (
    IRREGULAR_KINDS,
    IrregularSpec,
    add_irregular_to_spec,
    get_irregular,
    irregular_mjcf,
    make_irregular_mesh,
    sample_irregular_specs,
    standalone_mjcf,
)

SPEC = IrregularSpec(kind="L", seed=5, size=(0.45, 0.4, 0.5), mass=8.0)


@pytest.fixture(scope="module")
def cached(tmp_path_factory):
    cache = tmp_path_factory.mktemp("objects")
    return cache, get_irregular(SPEC, cache_dir=cache)


def _inside_convex(points: np.ndarray, hull: trimesh.Trimesh) -> np.ndarray:
    d = points @ hull.face_normals.T - np.sum(hull.face_normals * hull.triangles[:, 0], axis=1)
    return np.all(d <= 1e-9, axis=1)


@pytest.mark.parametrize("kind", IRREGULAR_KINDS)
def test_shapes_are_closed_and_fit_their_box(kind):
    mesh = make_irregular_mesh(kind, seed=2, size=(0.4, 0.3, 0.5))
    assert mesh.is_watertight and mesh.volume > 0
    np.testing.assert_allclose(mesh.bounds[1] - mesh.bounds[0], [0.4, 0.3, 0.5], atol=1e-9)
    np.testing.assert_allclose(mesh.bounds.mean(0), 0, atol=1e-9)
    again = make_irregular_mesh(kind, seed=2, size=(0.4, 0.3, 0.5))
    np.testing.assert_array_equal(mesh.vertices, again.vertices)
    if kind != "taper":
        assert mesh.volume < 0.97 * mesh.convex_hull.volume  # really non-convex


def test_pieces_convex_and_union_volume(cached):
    _, obj = cached
    src = obj.source_mesh()
    pieces = obj.pieces()
    assert len(pieces) >= 2  # an L is not convex
    assert all(p.is_convex for p in pieces)
    # union volume by Monte Carlo in the bounding box (points inside any convex piece)
    rng = np.random.default_rng(0)
    lo, hi = src.bounds
    pts = rng.uniform(lo - 0.01, hi + 0.01, size=(40000, 3))
    inside = np.zeros(len(pts), bool)
    for p in pieces:
        inside |= _inside_convex(pts, p)
    union = inside.mean() * np.prod(hi - lo + 0.02)
    assert union == pytest.approx(src.volume, rel=0.04)
    assert obj.manifest["volume"] == pytest.approx(src.volume)


def test_cache_hit_does_not_recompute(cached, monkeypatch):
    cache, obj = cached

    def boom(*a, **k):
        raise AssertionError("coacd called on a cache hit")

    monkeypatch.setattr(irr, "decompose", boom)
    again = get_irregular(SPEC, cache_dir=cache)
    assert again.path == obj.path and again.manifest == obj.manifest
    manifest = json.loads((obj.path / "manifest.json").read_text())
    assert manifest["pieces"] == [p.name for p in obj.piece_paths]
    assert not list(cache.glob(".tmp-*"))
    other = IrregularSpec(kind="L", seed=6, size=SPEC.size, mass=SPEC.mass)
    assert other.name != SPEC.name  # a different seed is a different cache entry
    with pytest.raises(AssertionError, match="coacd called"):
        get_irregular(other, cache_dir=cache)


def test_mjcf_fragment_loads_with_mass_and_inertia(cached):
    _, obj = cached
    frag = irregular_mjcf(obj, name="obj")
    m = mujoco.MjModel.from_xml_string(standalone_mjcf(frag))
    b = m.body("obj").id
    assert m.body_mass[b] == pytest.approx(obj.mass)
    np.testing.assert_allclose(m.body_ipos[b], obj.com, atol=1e-9)
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, m.body_iquat[b])
    r = r.reshape(3, 3)
    np.testing.assert_allclose(r @ np.diag(m.body_inertia[b]) @ r.T, obj.inertia, atol=1e-7)
    assert m.nmesh == len(obj.piece_paths) and m.body_geomnum[b] == len(obj.piece_paths)
    d = mujoco.MjData(m)
    for _ in range(250):
        mujoco.mj_step(m, d)
    assert d.xpos[b, 2] == pytest.approx(0.25, abs=5e-3)  # rests on its base, centre at h / 2

    spec = mujoco.MjSpec()
    add_irregular_to_spec(spec, obj, name="obj")
    m2 = spec.compile()
    assert m2.body_mass[m2.body("obj").id] == pytest.approx(obj.mass)


def test_sample_specs_cycle_kinds_and_stay_in_ranges():
    specs = sample_irregular_specs(6, seed=0)
    assert [s.kind for s in specs] == [IRREGULAR_KINDS[i % 4] for i in range(6)]
    assert all(0.3 <= s.size[0] <= 0.5 and 5 <= s.mass <= 15 for s in specs)
    assert [s.name for s in specs] == [s.name for s in sample_irregular_specs(6, seed=0)]
