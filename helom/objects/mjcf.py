"""MuJoCo bodies for irregular objects: one mesh asset and one mesh geom per coacd piece.

Mass and inertia come from the whole (undecomposed) mesh at uniform density, given explicitly as
`<inertial>`, so the geoms carry no mass and overlapping hull slivers do not count twice. Mesh files
are referenced by absolute path, which MuJoCo uses as is whatever the scene's `meshdir`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from helom.objects.irregular import IrregularObject


@dataclass
class MjcfFragment:
    asset: str  # <mesh .../> lines for the scene's <asset>
    body: str  # one <body> element for the <worldbody>
    mesh_names: list[str]
    geom_names: list[str]


def _f(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _full_inertia(i: np.ndarray) -> list[float]:
    """MuJoCo's fullinertia order: Ixx Iyy Izz Ixy Ixz Iyz."""
    return [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]


def _rest_pos(obj: IrregularObject, pos) -> list[float]:
    if pos is None:
        return [0.0, 0.0, 0.5 * float(obj.size[2])]  # bottom on the ground plane z = 0
    return [float(x) for x in pos]


def irregular_mjcf(
    obj: IrregularObject,
    name: str = "object",
    pos: tuple[float, float, float] | None = None,
    free: bool = True,
    rgba: tuple[float, float, float, float] = (0.85, 0.6, 0.2, 1.0),
    friction: float = 0.5,
    contype: int = 1,
    conaffinity: int = 1,
) -> MjcfFragment:
    """MJCF text for `obj` as a body named `name` (free joint `<name>_root` if `free`)."""
    mesh_names = [f"{name}_piece{i}" for i in range(len(obj.piece_paths))]
    geom_names = [f"{name}_geom{i}" for i in range(len(obj.piece_paths))]
    asset = "\n".join(
        f'<mesh name="{mn}" file="{p.resolve()}"/>' for mn, p in zip(mesh_names, obj.piece_paths, strict=True)
    )
    lines = [f'<body name="{name}" pos="{_f(_rest_pos(obj, pos))}">']
    if free:
        lines.append(f'  <freejoint name="{name}_root"/>')
    full = _f(_full_inertia(obj.inertia))
    lines.append(f'  <inertial pos="{_f(obj.com)}" mass="{obj.mass:.9g}" fullinertia="{full}"/>')
    for gn, mn in zip(geom_names, mesh_names, strict=True):
        lines.append(
            f'  <geom name="{gn}" type="mesh" mesh="{mn}" mass="0" rgba="{_f(rgba)}" '
            f'friction="{friction:.9g} 0.005 0.0001" contype="{contype}" conaffinity="{conaffinity}"/>'
        )
    lines.append("</body>")
    return MjcfFragment(asset=asset, body="\n".join(lines), mesh_names=mesh_names, geom_names=geom_names)


def standalone_mjcf(fragment: MjcfFragment, timestep: float = 0.002) -> str:
    """A complete model: ground plane, light, camera and the object (for tests and previews)."""
    return f"""<mujoco model="{fragment.mesh_names[0].rsplit("_piece", 1)[0]}">
  <option timestep="{timestep}"/>
  <asset>
{fragment.asset}
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <camera name="view" pos="1.2 -1.2 1.0" xyaxes="0.707 0.707 0 -0.35 0.35 0.87"/>
    <geom name="ground" type="plane" size="5 5 0.05" rgba="0.55 0.6 0.65 1"/>
{fragment.body}
  </worldbody>
</mujoco>
"""


def add_irregular_to_spec(
    spec: mujoco.MjSpec,
    obj: IrregularObject,
    name: str = "object",
    pos: tuple[float, float, float] | None = None,
    free: bool = True,
    parent: mujoco.MjsBody | None = None,
    rgba: tuple[float, float, float, float] = (0.85, 0.6, 0.2, 1.0),
    friction: float = 0.5,
    contype: int = 1,
    conaffinity: int = 1,
) -> mujoco.MjsBody:
    """Same body as `irregular_mjcf`, added to an MjSpec (the scene builder composes with MjSpec)."""
    parent = parent if parent is not None else spec.worldbody
    body = parent.add_body(name=name, pos=_rest_pos(obj, pos))
    if free:
        body.add_freejoint(name=f"{name}_root")
    body.explicitinertial = True
    body.mass = obj.mass
    body.ipos = obj.com.tolist()
    body.fullinertia = _full_inertia(obj.inertia)
    for i, p in enumerate(obj.piece_paths):
        spec.add_mesh(name=f"{name}_piece{i}", file=str(p.resolve()))
        g = body.add_geom(
            name=f"{name}_geom{i}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_piece{i}", mass=0
        )
        g.rgba = list(rgba)
        g.friction = [friction, 0.005, 0.0001]
        g.contype, g.conaffinity = contype, conaffinity
    return body
