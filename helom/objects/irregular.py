"""Irregular pushable objects: random watertight meshes (trimesh), convex decomposition (coacd), cache.

Shapes (all extruded footprints, so every mesh is a closed manifold without a boolean engine):
- "L", "T": unions of two rectangles (two boxes fused into one solid), random arm thicknesses;
- "star": a polygon of 7-10 vertices with radially perturbed corners (non-convex);
- "taper": a jittered 4-6-gon whose top face is shrunk (a tapered prism / frustum).
Each footprint is star-shaped about a known point (the rectangles' overlap, or the centre), so
top and bottom faces are triangulated as a fan from it. The mesh is scaled into a bounding box
of sampled length (x), width (y) and height (z) from the object table, with its origin at the
bounding-box centre (same body-frame convention as the primitive objects: bottom at z = -h/2).

Cache: `assets/objects/<kind>_s<seed>_<hash>/` holds `source.obj` (the whole mesh), the convex
pieces `piece_000.obj`, ... and `manifest.json` (mass, volume, COM, inertia about the COM from the
whole mesh at uniform density, piece list, coacd settings). The hash covers every parameter and
`GENERATOR_VERSION`, so a folder is reused only for the same inputs; it is written to a temporary
folder and renamed, so a crash never leaves a half-written entry.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from helom import ASSETS
from helom.objects.params import ObjectRanges

if TYPE_CHECKING:
    import trimesh

GENERATOR_VERSION = 1
IRREGULAR_KINDS = ("L", "T", "star", "taper")
DEFAULT_CACHE = ASSETS / "objects"


@dataclass(frozen=True)
class CoacdSettings:
    """coacd knobs; defaults are small (a few pieces in well under a second for these shapes)."""

    threshold: float = 0.05
    max_convex_hull: int = 8
    resolution: int = 500
    preprocess_mode: str = "off"  # our meshes are already closed manifolds
    mcts_iterations: int = 100


@dataclass(frozen=True)
class IrregularSpec:
    """Everything that determines one irregular object (and its cache key)."""

    kind: str
    seed: int
    size: tuple[float, float, float]  # bounding box length x, width y, height z (m)
    mass: float
    coacd: CoacdSettings = field(default_factory=CoacdSettings)

    def key(self) -> str:
        blob = json.dumps({"version": GENERATOR_VERSION, **asdict(self)}, sort_keys=True)
        return hashlib.sha1(blob.encode()).hexdigest()[:10]

    @property
    def name(self) -> str:
        return f"{self.kind}_s{self.seed}_{self.key()}"


@dataclass
class IrregularObject:
    """A cached irregular object; geometry in the body frame (origin at the bounding-box centre)."""

    path: Path
    manifest: dict

    @property
    def name(self) -> str:
        return self.manifest["name"]

    @property
    def piece_paths(self) -> list[Path]:
        return [self.path / p for p in self.manifest["pieces"]]

    @property
    def source_path(self) -> Path:
        return self.path / self.manifest["source"]

    @property
    def mass(self) -> float:
        return float(self.manifest["mass"])

    @property
    def com(self) -> np.ndarray:
        return np.asarray(self.manifest["com"])

    @property
    def inertia(self) -> np.ndarray:
        """Full 3x3 inertia about the COM in the body axes (kg m^2)."""
        return np.asarray(self.manifest["inertia"])

    @property
    def size(self) -> np.ndarray:
        return np.asarray(self.manifest["bbox_size"])

    def pieces(self) -> list[trimesh.Trimesh]:
        import trimesh

        return [trimesh.load(p, force="mesh", process=False) for p in self.piece_paths]

    def source_mesh(self) -> trimesh.Trimesh:
        import trimesh

        return trimesh.load(self.source_path, force="mesh", process=False)


def extrude_star_polygon(
    poly: np.ndarray, height: float, center: np.ndarray | None = None, top_scale: float = 1.0
) -> trimesh.Trimesh:
    """Closed prism over a counter-clockwise polygon that is star-shaped about `center`.

    The top face is the footprint scaled by `top_scale` about `center` (1 = straight prism).
    """
    import trimesh  # lazily: training on primitives (the GPU machine) runs without it

    poly = np.asarray(poly, dtype=np.float64)
    n = len(poly)
    c = poly.mean(0) if center is None else np.asarray(center, dtype=np.float64)
    area2 = np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    if area2 <= 0:
        raise ValueError("extrude_star_polygon: polygon must be counter-clockwise with positive area")
    bot = np.c_[poly, np.zeros(n)]
    top = np.c_[c + (poly - c) * top_scale, np.full(n, height)]
    verts = np.vstack([bot, top, [[c[0], c[1], 0.0]], [[c[0], c[1], height]]])
    cb, ct = 2 * n, 2 * n + 1
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [[cb, j, i], [ct, n + i, n + j], [i, j, n + j], [i, n + j, n + i]]
    mesh = trimesh.Trimesh(verts, np.asarray(faces), process=True)
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise ValueError("extrude_star_polygon: polygon is not star-shaped about its centre")
    return mesh


def _footprint(kind: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """Unit-ish footprint polygon (CCW), its fan centre, and the top scale."""
    if kind == "L":
        a, b = rng.uniform(0.35, 0.6, size=2)  # arm thicknesses as fractions of the box
        poly = [[0, 0], [1, 0], [1, a], [b, a], [b, 1], [0, 1]]
        return np.asarray(poly, float), np.array([0.5 * b, 0.5 * a]), 1.0
    if kind == "T":
        t, s = rng.uniform(0.3, 0.5), rng.uniform(0.3, 0.5)  # bar depth, stem width
        x0, x1 = 0.5 - 0.5 * s, 0.5 + 0.5 * s
        poly = [[x0, 0], [x1, 0], [x1, 1 - t], [1, 1 - t], [1, 1], [0, 1], [0, 1 - t], [x0, 1 - t]]
        return np.asarray(poly, float), np.array([0.5, 1 - 0.5 * t]), 1.0
    if kind == "star":
        n = int(rng.integers(7, 11))
        ang = (np.arange(n) + rng.uniform(-0.25, 0.25, n)) * 2 * np.pi / n
        rad = rng.uniform(0.45, 0.8, n)
        rad[::2] = rng.uniform(0.9, 1.0, len(rad[::2]))  # alternate long and short rays: non-convex
        return np.c_[rad * np.cos(ang), rad * np.sin(ang)], np.zeros(2), 1.0
    if kind == "taper":
        n = int(rng.integers(4, 7))
        ang = (np.arange(n) + rng.uniform(-0.15, 0.15, n)) * 2 * np.pi / n
        return np.c_[np.cos(ang), np.sin(ang)], np.zeros(2), float(rng.uniform(0.5, 0.8))
    raise ValueError(f"irregular kind {kind!r}: expected one of {IRREGULAR_KINDS}")


def make_irregular_mesh(kind: str, seed: int, size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Random closed mesh of `kind` fitted to the bounding box `size`, centred at the origin."""
    rng = np.random.default_rng(
        [GENERATOR_VERSION, seed, IRREGULAR_KINDS.index(kind) if kind in IRREGULAR_KINDS else -1]
    )
    poly, center, top_scale = _footprint(kind, rng)
    lo, hi = poly.min(0), poly.max(0)
    scale = np.asarray(size[:2]) / (hi - lo)
    poly = (poly - lo) * scale
    center = (center - lo) * scale
    mesh = extrude_star_polygon(poly, float(size[2]), center, top_scale)
    mesh.apply_translation(-mesh.bounds.mean(0))
    return mesh


def decompose(mesh: trimesh.Trimesh, settings: CoacdSettings, seed: int = 0) -> list[trimesh.Trimesh]:
    """Convex pieces of `mesh` by coacd (each piece is returned as its convex hull)."""
    import coacd
    import trimesh

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
        threshold=settings.threshold,
        max_convex_hull=settings.max_convex_hull,
        resolution=settings.resolution,
        preprocess_mode=settings.preprocess_mode,
        mcts_iterations=settings.mcts_iterations,
        seed=seed,
    )
    # coacd's hulls are convex up to float noise; re-hulling makes convexity exact for MuJoCo.
    return [trimesh.Trimesh(v, f, process=True).convex_hull for v, f in parts]


def mass_properties(mesh: trimesh.Trimesh, mass: float) -> dict:
    """Volume, COM and inertia (about the COM, body axes) of `mesh` at uniform density."""
    vol = float(mesh.volume)
    m = mesh.copy()
    m.density = mass / vol
    inertia = np.asarray(m.moment_inertia)
    return {"volume": vol, "com": np.asarray(m.center_mass).tolist(), "inertia": inertia.tolist()}


def get_irregular(spec: IrregularSpec, cache_dir: Path | str | None = None) -> IrregularObject:
    """The object for `spec`, from the cache if there, else generated, decomposed and cached."""
    cache_dir = Path(cache_dir) if cache_dir is not None else DEFAULT_CACHE
    target = cache_dir / spec.name
    manifest_path = target / "manifest.json"
    if manifest_path.is_file():
        manifest = json.loads(manifest_path.read_text())
        obj = IrregularObject(target, manifest)
        if all(p.is_file() for p in [*obj.piece_paths, obj.source_path]):
            return obj
        shutil.rmtree(target)  # an entry with missing files is rebuilt, not half used

    if spec.kind not in IRREGULAR_KINDS:
        raise ValueError(f"IrregularSpec.kind {spec.kind!r}: expected one of {IRREGULAR_KINDS}")
    if spec.mass <= 0 or min(spec.size) <= 0:
        raise ValueError(
            f"IrregularSpec {spec.name}: mass and size must be positive, got {spec.mass}, {spec.size}"
        )
    mesh = make_irregular_mesh(spec.kind, spec.seed, spec.size)
    t0 = time.perf_counter()
    pieces = decompose(mesh, spec.coacd, seed=spec.seed)
    seconds = time.perf_counter() - t0

    cache_dir.mkdir(parents=True, exist_ok=True)
    tmp = cache_dir / f".tmp-{spec.name}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    mesh.export(tmp / "source.obj")
    names = []
    for i, p in enumerate(pieces):
        names.append(f"piece_{i:03d}.obj")
        p.export(tmp / names[-1])
    manifest = {
        "name": spec.name,
        "kind": spec.kind,
        "seed": spec.seed,
        "generator_version": GENERATOR_VERSION,
        "spec": asdict(spec),
        "bbox_size": (mesh.bounds[1] - mesh.bounds[0]).tolist(),
        "mass": spec.mass,
        **mass_properties(mesh, spec.mass),
        "source": "source.obj",
        "pieces": names,
        "piece_volumes": [float(p.volume) for p in pieces],
        "decompose_seconds": round(seconds, 3),
        "frame": "origin at bounding-box centre, z up, metres; inertia about com in body axes",
    }
    (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1))
    try:
        os.replace(tmp, target)
    except OSError:  # another process cached it first: keep theirs
        shutil.rmtree(tmp, ignore_errors=True)
    return IrregularObject(target, json.loads((target / "manifest.json").read_text()))


def sample_irregular_specs(
    n: int,
    seed: int = 0,
    ranges: ObjectRanges | None = None,
    kinds: tuple[str, ...] = IRREGULAR_KINDS,
    coacd: CoacdSettings | None = None,
) -> list[IrregularSpec]:
    """`n` specs cycling through `kinds`, sizes and masses drawn from the object table."""
    ranges = ranges or ObjectRanges()
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        size = (
            float(rng.uniform(*ranges.length)),
            float(rng.uniform(*ranges.width)),
            float(rng.uniform(*ranges.height)),
        )
        out.append(
            IrregularSpec(
                kind=kinds[i % len(kinds)],
                seed=int(rng.integers(0, 2**31 - 1)),
                size=tuple(round(s, 4) for s in size),
                mass=round(float(rng.uniform(*ranges.mass)), 3),
                coacd=coacd or CoacdSettings(),
            )
        )
    return out
