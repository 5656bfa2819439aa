"""Pushable objects: per-world primitive parameters (paper's object table) and irregular coacd meshes.

- `sample_object_params` / `ObjectParams`: seeded per-world box/cylinder parameters (params.py).
- `object_batch_arrays` / `apply_object_batch`: per-world mujoco_warp model arrays (batch.py).
- `get_irregular` / `IrregularSpec`: random meshes decomposed by coacd, cached under assets/objects.
- `irregular_mjcf` / `add_irregular_to_spec`: a MuJoCo body with one mesh geom per convex piece.
"""

from helom.objects.batch import ObjectSceneError, apply_object_batch, object_batch_arrays
from helom.objects.irregular import (
    DEFAULT_CACHE,
    IRREGULAR_KINDS,
    CoacdSettings,
    IrregularObject,
    IrregularSpec,
    get_irregular,
    make_irregular_mesh,
    sample_irregular_specs,
)
from helom.objects.mjcf import MjcfFragment, add_irregular_to_spec, irregular_mjcf, standalone_mjcf
from helom.objects.params import (
    BOX,
    CYLINDER,
    ObjectParams,
    ObjectRanges,
    box_inertia,
    cylinder_inertia,
    sample_object_params,
    shape_inertia,
)

__all__ = [
    "BOX",
    "CYLINDER",
    "DEFAULT_CACHE",
    "IRREGULAR_KINDS",
    "CoacdSettings",
    "IrregularObject",
    "IrregularSpec",
    "MjcfFragment",
    "ObjectParams",
    "ObjectRanges",
    "ObjectSceneError",
    "add_irregular_to_spec",
    "apply_object_batch",
    "box_inertia",
    "cylinder_inertia",
    "get_irregular",
    "irregular_mjcf",
    "make_irregular_mesh",
    "object_batch_arrays",
    "sample_irregular_specs",
    "sample_object_params",
    "shape_inertia",
    "standalone_mjcf",
]
