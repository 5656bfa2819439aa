"""Which robot parts touch a pushed object, how high and how: the evidence behind a tipped object.

A pushed object tips when it is pushed too high for its friction and footprint (tipping before
sliding when mu h > half its depth along the push) or lifted at an edge, so an evaluation that knows
which parts touched it (feet, shanks, thighs, chassis), at what height and how vertical the contact
normal was, just before each episode ended, can tell a tipping push from bad luck.
`object_contact_parts` reads mujoco_warp's contact list once per control step;
`ObjectContactParts` owns its per-geom tables and output.

Parts are named from the geom names (`part_of`): Daisy's "L1_foot", "L1_tibia", "L1_femur",
"chassis"; any other robot geom is "other", so another robot still gets the heights and "other".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import warp as wp

from kernels.planner_obs import CONTACT_CONSTRAINT

wp.set_module_options({"enable_backward": False})

PARTS: tuple[str, ...] = ("foot", "tibia", "femur", "chassis", "other")
"""Robot parts told apart (columns 0..4 of `ObjectContactParts.out`; then HEIGHT, NORMAL_Z)."""
HEIGHT = len(PARTS)
"""Column of the highest robot-object contact point (world z, m)."""
NORMAL_Z = len(PARTS) + 1
"""Column of the largest |z| of a robot-object contact normal: 0 for a push on a vertical face, near 1
for a part pressing on the object from below or above (an edge, the bottom, the top)."""


def part_of(name: str | None) -> int:
    """PARTS index of a robot geom called `name` (its last "_" word, or the whole name; else other)."""
    word = (name or "").rsplit("_", 1)[-1]
    return PARTS.index(word) if word in PARTS[:-1] else len(PARTS) - 1


@wp.kernel
def object_contact_parts(
    # In:
    geom_part: wp.array[int],
    geom_is_object: wp.array[int],
    # Data in:
    nacon_in: wp.array[int],
    contact_geom_in: wp.array[wp.vec2i],
    contact_worldid_in: wp.array[int],
    contact_dist_in: wp.array[float],
    contact_type_in: wp.array[int],
    contact_pos_in: wp.array[wp.vec3],
    contact_frame_in: wp.array[wp.mat33],
    # Out:
    out: wp.array2d[float],
):
    """out[w, k] = 1 if robot part k touches an object geom in world w, out[w, HEIGHT] = the highest
    such contact point (world z, m), out[w, NORMAL_Z] the largest |z| of their normals (the frame's
    first row). Launch (naconmax,) after zeroing `out` (heights are >= 0 on the ground); entries at or
    beyond nacon are stale and skipped, as are contacts inside a positive margin (dist > 0).

    geom_part (ngeom,): PARTS index of a robot geom, -1 for the rest; geom_is_object (ngeom,) 0 / 1.
    """
    cid = wp.tid()
    if cid >= nacon_in[0]:
        return
    if (contact_type_in[cid] & CONTACT_CONSTRAINT) == 0 or contact_dist_in[cid] > 0.0:
        return
    g = contact_geom_in[cid]
    if g[0] < 0 or g[1] < 0:
        return
    part = int(-1)  # noqa: UP018 (Warp: dynamic, not constant)
    if geom_is_object[g[1]] != 0:
        part = geom_part[g[0]]
    elif geom_is_object[g[0]] != 0:
        part = geom_part[g[1]]
    if part < 0:
        return
    w = contact_worldid_in[cid]
    wp.atomic_max(out, w, part, 1.0)
    wp.atomic_max(out, w, HEIGHT, contact_pos_in[cid][2])
    wp.atomic_max(out, w, NORMAL_Z, wp.abs(contact_frame_in[cid][0, 2]))


class ObjectContactParts:
    """Owns `out` (nworld, len(PARTS) + 2): part flags, the highest contact (m), the largest |normal z|.

    `names` (ngeom,) geom names, `robot` / `object_geomid` the geoms of the robot and of the object.
    """

    def __init__(
        self,
        nworld: int,
        names: Sequence[str | None],
        robot: Sequence[int],
        object_geomid: Sequence[int],
        device: wp.DeviceLike = None,
    ) -> None:
        ngeom = len(names)
        part = np.full(ngeom, -1, np.int32)
        for g in robot:
            part[g] = part_of(names[g])
        is_obj = np.zeros(ngeom, np.int32)
        is_obj[np.asarray(object_geomid, np.int64)] = 1
        if (part[is_obj == 1] >= 0).any():
            raise ValueError("kernels/object_contacts.py ObjectContactParts: a geom is both robot and object")
        self.device = wp.get_device(device)
        self.geom_part = wp.array(part, dtype=int, device=self.device)
        self.geom_is_object = wp.array(is_obj, dtype=int, device=self.device)
        self.out = wp.zeros((nworld, NORMAL_Z + 1), dtype=float, device=self.device)

    def compute(self, d) -> None:
        """This step's parts and height from a mujoco_warp Data `d` (its contact list)."""
        c = d.contact
        self.out.zero_()
        wp.launch(
            object_contact_parts,
            dim=c.dist.shape[0],
            inputs=[
                self.geom_part,
                self.geom_is_object,
                d.nacon,
                c.geom,
                c.worldid,
                c.dist,
                c.type,
                c.pos,
                c.frame,
            ],
            outputs=[self.out],
            device=self.device,
        )
