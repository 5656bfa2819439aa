"""Per-world parameters of the pushable primitive objects (paper, object table and section III-C.2).

Frames and units: every object body has its origin at the geometric centre of its shape, x along the
length, y along the width, z up; sizes are full extents in metres, masses in kg.

Cylinder convention: a MuJoCo cylinder is round, so one horizontal dimension has to go. We keep the
sampled **width** and set radius = width / 2; the sampled length is replaced by the width, so
`size` always holds the true bounding box (diameter, diameter, height). This matches the scene
builder (`helom.model.scene`: cylinder radius = box half-width).

Choices beyond the paper's table (documented because the privileged critic observes them):
- COM offset: U(-0.05, 0.05) m per axis in the body frame (smallest half extent is 0.125 m, so the
  COM stays inside the shape). The paper lists COM among the privileged inputs but gives no range.
- Inertia: the uniform-density central inertia of the shape (box / solid cylinder) with the sampled
  mass, in the body axes (principal, so `body_iquat` is identity). It is used unchanged about the
  shifted COM: the shift stands for a displaced internal load, not for moving the whole shape.
- Restitution: a placeholder, 0 by default (`ObjectRanges.restitution`). MuJoCo has no restitution
  coefficient; bounciness follows from the contact `solref` damping ratio, which the scene keeps at
  its default (critically damped, i.e. e ~ 0). The value is carried so the 20-d privileged
  observation has its slot.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

BOX = 0
CYLINDER = 1
OBJECT_TYPE_NAMES = {BOX: "box", CYLINDER: "cylinder"}


@dataclass(frozen=True)
class ObjectRanges:
    """Uniform sampling ranges (low, high). Defaults are the paper's object table."""

    length: tuple[float, float] = (0.3, 0.5)
    width: tuple[float, float] = (0.25, 0.5)
    height: tuple[float, float] = (0.45, 0.6)
    mass: tuple[float, float] = (5.0, 15.0)
    friction: tuple[float, float] = (0.3, 0.8)
    ground_friction: tuple[float, float] = (0.3, 1.0)
    com_offset: tuple[tuple[float, float], ...] = ((-0.05, 0.05), (-0.05, 0.05), (-0.05, 0.05))
    restitution: tuple[float, float] = (0.0, 0.0)
    cylinder_fraction: float = 0.5
    """Share of cylinders; the paper samples boxes and cylinders 1:1."""

    def validate(self) -> None:
        if not 0.0 <= self.cylinder_fraction <= 1.0:
            raise ValueError(
                f"ObjectRanges.cylinder_fraction: expected in [0, 1], got {self.cylinder_fraction}"
            )
        if len(self.com_offset) != 3:
            raise ValueError(f"ObjectRanges.com_offset: expected 3 (low, high) pairs, got {self.com_offset}")
        pairs = [
            (f.name, getattr(self, f.name))
            for f in fields(self)
            if f.name not in ("com_offset", "cylinder_fraction")
        ]
        pairs += [(f"com_offset[{i}]", r) for i, r in enumerate(self.com_offset)]
        for name, (lo, hi) in pairs:
            if not lo <= hi:
                raise ValueError(f"ObjectRanges.{name}: expected low <= high, got {(lo, hi)}")
        for name in ("length", "width", "height", "mass"):
            if getattr(self, name)[0] <= 0:
                raise ValueError(f"ObjectRanges.{name}: expected positive values, got {getattr(self, name)}")


@dataclass
class ObjectParams:
    """Per-world object parameters; every array has leading dimension nworld."""

    type: np.ndarray  # (n,) int32, BOX or CYLINDER
    size: np.ndarray  # (n, 3) full extents x, y, z (m); a cylinder has size[:, 0] == size[:, 1]
    mass: np.ndarray  # (n,) kg
    friction: np.ndarray  # (n,) sliding friction of the object's surface
    ground_friction: np.ndarray  # (n,) sliding friction of the ground in that world
    com_offset: np.ndarray  # (n, 3) COM in the body frame (m)
    inertia: np.ndarray  # (n, 3) principal inertia about the COM in the body axes (kg m^2)
    restitution: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n,) placeholder, see module doc

    @property
    def nworld(self) -> int:
        return int(self.type.shape[0])

    @property
    def radius(self) -> np.ndarray:
        """Cylinder radius (width / 2) for every world (meaningful where type == CYLINDER)."""
        return 0.5 * self.size[:, 1]

    def take(self, idx: np.ndarray | slice) -> ObjectParams:
        """The parameters of a subset of worlds (e.g. the worlds being reset)."""
        return ObjectParams(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    @staticmethod
    def concatenate(parts: list[ObjectParams]) -> ObjectParams:
        return ObjectParams(
            **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(ObjectParams)}
        )


def box_inertia(mass: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Central principal inertia (n, 3) of solid boxes with full extents `size` (n, 3)."""
    mass = np.asarray(mass, dtype=np.float64)[..., None]
    sq = np.asarray(size, dtype=np.float64) ** 2
    return (
        mass
        / 12.0
        * np.stack([sq[..., 1] + sq[..., 2], sq[..., 0] + sq[..., 2], sq[..., 0] + sq[..., 1]], -1)
    )


def cylinder_inertia(mass: np.ndarray, radius: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Central principal inertia (n, 3) of solid cylinders with their axis along z."""
    m = np.asarray(mass, dtype=np.float64)
    r2 = np.asarray(radius, dtype=np.float64) ** 2
    h2 = np.asarray(height, dtype=np.float64) ** 2
    ixy = m * (3.0 * r2 + h2) / 12.0
    return np.stack([ixy, ixy, 0.5 * m * r2], -1)


def shape_inertia(obj_type: np.ndarray, mass: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Inertia (n, 3) for a mix of boxes and cylinders (cylinder radius = size[:, 1] / 2)."""
    obj_type = np.asarray(obj_type)
    size = np.asarray(size, dtype=np.float64)
    box = box_inertia(mass, size)
    cyl = cylinder_inertia(mass, 0.5 * size[:, 1], size[:, 2])
    return np.where((obj_type == CYLINDER)[:, None], cyl, box)


def sample_object_params(
    nworld: int, seed: int | np.random.Generator = 0, ranges: ObjectRanges | None = None
) -> ObjectParams:
    """Sample `nworld` objects. Boxes and cylinders come in the ratio `cylinder_fraction` exactly
    (rounded; the odd one out is a coin flip), shuffled over the worlds, so a batch is 1:1 by default.

    `seed` is an int (reproducible) or a numpy Generator (to continue a stream, e.g. at resets).
    """
    if nworld < 1:
        raise ValueError(f"sample_object_params: nworld must be >= 1, got {nworld}")
    ranges = ranges or ObjectRanges()
    ranges.validate()
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    exact = nworld * ranges.cylinder_fraction
    ncyl = int(np.floor(exact)) + int(rng.random() < exact - np.floor(exact))
    obj_type = np.zeros(nworld, dtype=np.int32)
    obj_type[:ncyl] = CYLINDER
    obj_type = rng.permutation(obj_type).astype(np.int32)

    def u(r: tuple[float, float], shape: tuple[int, ...] = (nworld,)) -> np.ndarray:
        return rng.uniform(r[0], r[1], size=shape)

    size = np.stack([u(ranges.length), u(ranges.width), u(ranges.height)], -1)
    size[obj_type == CYLINDER, 0] = size[obj_type == CYLINDER, 1]
    mass = u(ranges.mass)
    friction = u(ranges.friction)
    ground_friction = u(ranges.ground_friction)
    com = np.stack([u(r) for r in ranges.com_offset], -1)
    restitution = u(ranges.restitution)
    return ObjectParams(
        type=obj_type,
        size=size,
        mass=mass,
        friction=friction,
        ground_friction=ground_friction,
        com_offset=com,
        inertia=shape_inertia(obj_type, mass, size),
        restitution=restitution,
    )
